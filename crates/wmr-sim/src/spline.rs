//! Waypoint splines (§6): time-stamped waypoints `(tᵢ, xᵢ, yᵢ)`, `i = 0 … n`, interpolated by a
//! C²-continuous cubic spline in `x(t)` and in `y(t)` separately, and turned into a unicycle
//! reference by differential flatness ([`FlatOutput::to_reference`]).
//!
//! # The spline
//!
//! Each coordinate `S(t)` (x or y, m) is a cubic on every piece `[tᵢ, tᵢ₊₁]`. With the step
//! `hᵢ = tᵢ₊₁ − tᵢ` (s), the chord slope `δᵢ = (Sᵢ₊₁ − Sᵢ)/hᵢ` (m/s), the local time
//! `τ = t − tᵢ` (s) and the unknown *moments* `Mᵢ = S''(tᵢ)` (m/s²) (Stoer & Bulirsch,
//! *Introduction to Numerical Analysis*, 3rd ed., §2.4.2):
//!
//! ```text
//! S(t) = Sᵢ + bᵢ τ + (Mᵢ/2) τ² + (Mᵢ₊₁ − Mᵢ)/(6hᵢ) τ³,        bᵢ = δᵢ − hᵢ (2Mᵢ + Mᵢ₊₁)/6
//! ```
//!
//! This interpolates both ends of the piece and makes `S''` continuous by construction.
//! Continuity of `S'` at every interior knot `i = 1 … n−1` gives
//!
//! ```text
//! hᵢ₋₁ Mᵢ₋₁ + 2(hᵢ₋₁ + hᵢ) Mᵢ + hᵢ Mᵢ₊₁ = 6 (δᵢ − δᵢ₋₁)
//! ```
//!
//! and one [`EndCondition`] at each end closes the system (de Boor, *A Practical Guide to
//! Splines*, rev. ed. 2001, ch. IV; Burden & Faires, *Numerical Analysis*, 9th ed., §3.5,
//! algorithms 3.4 and 3.5):
//!
//! ```text
//! natural      M₀ = 0                                  Mₙ = 0
//! clamped      2h₀ M₀ + h₀ M₁ = 6 (δ₀ − S'₀)             hₙ₋₁ Mₙ₋₁ + 2hₙ₋₁ Mₙ = 6 (S'ₙ − δₙ₋₁)
//! not-a-knot   S''' continuous at t₁:                  S''' continuous at tₙ₋₁:
//!              h₁ M₀ − (h₀ + h₁) M₁ + h₀ M₂ = 0        hₙ₋₁ Mₙ₋₂ − (hₙ₋₂ + hₙ₋₁) Mₙ₋₁ + hₙ₋₂ Mₙ = 0
//! ```
//!
//! A not-a-knot row has three entries; `M₀` (or `Mₙ`) is eliminated with it from the first (last)
//! interior row, which becomes
//!
//! ```text
//! (h₀ + h₁)(h₀ + 2h₁)/h₁ · M₁ + (h₁² − h₀²)/h₁ · M₂ = 6 (δ₁ − δ₀)
//! ```
//!
//! (mirrored at the end), and `M₀ = ((h₀ + h₁) M₁ − h₀ M₂)/h₁` is recovered after the solve. Every
//! row of the resulting tridiagonal system is strictly diagonally dominant, so it is solved without
//! pivoting by the Thomas algorithm in O(n) (Burden & Faires §6.6, algorithm 6.7). The `x` and `y`
//! systems share their matrix and are solved together.
//!
//! The default end condition is **not-a-knot** at both ends (MATLAB's `spline`, SciPy's
//! `CubicSpline`): it reproduces any cubic polynomial exactly and keeps the O(h⁴) accuracy up to the
//! ends, which matters for sampled data ([`crate::sampled`]). Short inputs, where a not-a-knot end
//! has no interior knot of its own:
//! - 2 waypoints: a not-a-knot end takes the chord slope `δ₀` (clamped), so two not-a-knot ends give
//!   the straight line at constant speed;
//! - 3 waypoints with not-a-knot at both ends: both conditions are the same equation; the spline is
//!   the parabola through the three points (`M₀ = M₁ = M₂`, `S''' = 0`).
//!
//! At least [`MIN_WAYPOINTS`]` = 2` waypoints are needed, with strictly increasing times.
//!
//! # The reference
//!
//! On `[t₀, tₙ]` the reference is the flatness map of `(x, y)` and their first three derivatives
//! (see [`wmr_core::reference`]); `x⃛, y⃛` are constant on each piece, so `ω̇_r` jumps at the knots
//! while the pose, `v_r`, `ω_r` (and the curvature `ω_r/v_r`) and `v̇_r` are continuous.
//!
//! **Outside `[t₀, tₙ]`** time is clamped: the reference stands still at the end point with
//! `v_r = ω_r = v̇_r = ω̇_r = 0`, and `θ_r` holds the heading of the curve *at* that end (not 0).
//! Where the curve itself stops (`ẋ = ẏ = 0`, e.g. a clamped zero end velocity) the heading is
//! the one-sided limit of the direction of motion: `(ẋ, ẏ) ≈ (ẍ, ÿ) τ + (x⃛, y⃛) τ²/2` near the
//! stop, so it is the direction of `± (ẍ, ÿ)` (+ for the motion after the stop, − before it), or
//! of `(x⃛, y⃛)` if the acceleration vanishes too. At such a point `v_r = 0` and the other rates are
//! returned as 0 ([`FlatOutput::to_reference`]).
//!
//! ```
//! use wmr_sim::spline::WaypointSpline;
//! use wmr_core::reference::Reference;
//! // A quarter turn through four waypoints.
//! let s = WaypointSpline::new(&[0.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 1.7, 2.0], &[0.0, 0.3, 1.0, 2.0])?;
//! let r = s.eval(2.0);
//! assert!((r.pose.x - 1.7).abs() < 1e-12 && (r.pose.y - 1.0).abs() < 1e-12);
//! assert!(r.v > 0.0 && r.omega > 0.0); // turning left
//! // After the last waypoint the reference waits at (2, 2), still facing its final heading.
//! let end = s.eval(10.0);
//! assert_eq!((end.pose.x, end.pose.y, end.v, end.omega), (2.0, 2.0, 0.0, 0.0));
//! assert!((end.pose.theta - s.eval(3.0).pose.theta).abs() < 1e-12);
//! # Ok::<(), wmr_sim::spline::SplineError>(())
//! ```

use thiserror::Error;
use wmr_core::kinematics::Pose;
use wmr_core::reference::{FlatOutput, RefPoint, Reference};

/// The fewest waypoints a [`WaypointSpline`] accepts (one piece).
pub const MIN_WAYPOINTS: usize = 2;

/// The condition that closes the spline system at one end (formulas in the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[non_exhaustive]
pub enum EndCondition {
    /// The third derivative is continuous at the knot next to this end: the two end pieces are
    /// one cubic. Exact for cubic polynomials. The default.
    #[default]
    NotAKnot,
    /// Zero second derivative at this end: `ẍ = ÿ = 0`, so `v̇_r = 0` and `ω_r = 0` there.
    Natural,
    /// The velocity `(ẋ, ẏ)` at this end, m/s. `[0.0, 0.0]` starts or ends at rest.
    Clamped([f64; 2]),
}

/// Why waypoints cannot make a spline.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum SplineError {
    /// `times`, `xs` and `ys` differ in length.
    #[error("times, xs and ys must have the same length, got {times}, {xs} and {ys}")]
    LengthMismatch {
        /// Length of `times`.
        times: usize,
        /// Length of `xs`.
        xs: usize,
        /// Length of `ys`.
        ys: usize,
    },
    /// Fewer than [`MIN_WAYPOINTS`] waypoints.
    #[error("a spline needs at least {MIN_WAYPOINTS} waypoints, got {got}")]
    TooFewWaypoints {
        /// Number of waypoints given.
        got: usize,
    },
    /// A time or coordinate is NaN or infinite.
    #[error("waypoint {index}: {name} = {value} is not finite")]
    NonFinite {
        /// Index of the waypoint (0-based).
        index: usize,
        /// `"t"`, `"x"` or `"y"`.
        name: &'static str,
        /// The offending value.
        value: f64,
    },
    /// `t[index] ≤ t[index − 1]`.
    #[error("waypoint {index}: t = {t} is not greater than the previous t = {prev} (waypoint {}); times must be strictly increasing", .index - 1)]
    NotIncreasing {
        /// Index of the waypoint (0-based, ≥ 1).
        index: usize,
        /// `t[index − 1]`, s.
        prev: f64,
        /// `t[index]`, s.
        t: f64,
    },
    /// A clamped end velocity is NaN or infinite.
    #[error("{end} velocity: {component} = {value} m/s is not finite")]
    NonFiniteVelocity {
        /// `"start"` or `"end"`.
        end: &'static str,
        /// `"ẋ"` or `"ẏ"`.
        component: &'static str,
        /// The offending value, m/s.
        value: f64,
    },
    /// The waypoints are finite but so close in time (or so far apart in space) that the
    /// spline's coefficients overflow.
    #[error("waypoints {index} and {}: the spline through them is not finite (times {t0} and {t1} s are too close for the distance between the points)", .index + 1)]
    Singular {
        /// Index of the first waypoint of the piece.
        index: usize,
        /// Its time, s.
        t0: f64,
        /// The next waypoint's time, s.
        t1: f64,
    },
}

/// A C² cubic spline through time-stamped waypoints, as a [`Reference`] (module docs).
///
/// Built once (O(n) time and memory); [`Reference::eval`] is O(log n) (binary search for the
/// piece) and allocates nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct WaypointSpline {
    /// Knot times `t₀ < … < tₙ`, s.
    knots: Vec<f64>,
    /// Piece `i`: the coefficients `[c₀, c₁, c₂, c₃]` of x and of y, `S = c₀ + c₁τ + c₂τ² + c₃τ³`.
    coeffs: Vec<[[f64; 4]; 2]>,
    /// First and last waypoint, m.
    ends: [[f64; 2]; 2],
    /// Heading at `t₀` and at `tₙ` (one-sided limits where the curve stops there), rad.
    end_headings: [f64; 2],
}

impl WaypointSpline {
    /// The spline through `(times[i], xs[i], ys[i])` (s, m, m) with not-a-knot ends.
    pub fn new(times: &[f64], xs: &[f64], ys: &[f64]) -> Result<Self, SplineError> {
        Self::with_end_conditions(times, xs, ys, EndCondition::NotAKnot, EndCondition::NotAKnot)
    }

    /// The spline through `(times[i], xs[i], ys[i])` (s, m, m) with the given end conditions.
    ///
    /// Errors: lengths differ, fewer than [`MIN_WAYPOINTS`] waypoints, a non-finite value, times
    /// not strictly increasing (the first offending waypoint is named), a non-finite clamped
    /// velocity.
    pub fn with_end_conditions(times: &[f64], xs: &[f64], ys: &[f64], start: EndCondition, end: EndCondition) -> Result<Self, SplineError> {
        validate(times, xs, ys, start, end)?;
        let n = times.len() - 1; // pieces
        let h: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let pts: Vec<[f64; 2]> = xs.iter().zip(ys).map(|(&x, &y)| [x, y]).collect();
        let delta: Vec<[f64; 2]> = (0..n).map(|i| sub(pts[i + 1], pts[i]).map(|d| d / h[i])).collect();

        // With one piece a not-a-knot end has no knot of its own: use the chord slope.
        let one_piece = |c: EndCondition, slope: [f64; 2]| match c {
            EndCondition::NotAKnot if n == 1 => EndCondition::Clamped(slope),
            c => c,
        };
        let (start, end) = (one_piece(start, delta[0]), one_piece(end, delta[n - 1]));
        let parabola = n == 2 && start == EndCondition::NotAKnot && end == EndCondition::NotAKnot;

        // Row i: a[i] M[i−1] + b[i] M[i] + c[i] M[i+1] = d[i]. Rows 0 and n default to M = 0.
        let (mut a, mut b, mut c) = (vec![0.0; n + 1], vec![1.0; n + 1], vec![0.0; n + 1]);
        let mut d = vec![[0.0; 2]; n + 1];
        for i in 1..n {
            (a[i], b[i], c[i]) = (h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]);
            d[i] = sub(delta[i], delta[i - 1]).map(|x| 6.0 * x);
        }
        match start {
            EndCondition::Natural => {}
            EndCondition::Clamped(v) => {
                (b[0], c[0]) = (2.0 * h[0], h[0]);
                d[0] = sub(delta[0], v).map(|x| 6.0 * x);
            }
            EndCondition::NotAKnot if parabola => c[0] = -1.0, // M₀ = M₁
            EndCondition::NotAKnot => {
                // M₀ eliminated from row 1; row 0 stays a placeholder until after the solve.
                let (h0, h1) = (h[0], h[1]);
                (a[1], b[1], c[1]) = (0.0, (h0 + h1) * (h0 + 2.0 * h1) / h1, (h1 * h1 - h0 * h0) / h1);
            }
        }
        match end {
            EndCondition::Natural => {}
            EndCondition::Clamped(v) => {
                (a[n], b[n]) = (h[n - 1], 2.0 * h[n - 1]);
                d[n] = sub(v, delta[n - 1]).map(|x| 6.0 * x);
            }
            EndCondition::NotAKnot if parabola => a[n] = -1.0, // M₂ = M₁
            EndCondition::NotAKnot => {
                let (hp, hl) = (h[n - 2], h[n - 1]);
                (a[n - 1], b[n - 1], c[n - 1]) = ((hp * hp - hl * hl) / hp, (hp + hl) * (2.0 * hp + hl) / hp, 0.0);
            }
        }
        solve_tridiagonal(&a, &b, &mut c, &mut d);
        let mut m = d;
        if start == EndCondition::NotAKnot && !parabola {
            let (h0, h1) = (h[0], h[1]);
            m[0] = [0, 1].map(|k| ((h0 + h1) * m[1][k] - h0 * m[2][k]) / h1);
        }
        if end == EndCondition::NotAKnot && !parabola {
            let (hp, hl) = (h[n - 2], h[n - 1]);
            m[n] = [0, 1].map(|k| ((hp + hl) * m[n - 1][k] - hl * m[n - 2][k]) / hp);
        }

        let coeffs = (0..n)
            .map(|i| {
                [0, 1].map(|k| {
                    let (m0, m1) = (m[i][k], m[i + 1][k]);
                    [pts[i][k], delta[i][k] - h[i] * (2.0 * m0 + m1) / 6.0, 0.5 * m0, (m1 - m0) / (6.0 * h[i])]
                })
            })
            .collect::<Vec<[[f64; 4]; 2]>>();
        if let Some(index) = coeffs.iter().position(|c| c.iter().flatten().any(|v| !v.is_finite())) {
            return Err(SplineError::Singular { index, t0: times[index], t1: times[index + 1] });
        }
        let mut spline = Self { knots: times.to_vec(), coeffs, ends: [pts[0], pts[n]], end_headings: [0.0; 2] };
        spline.end_headings = [heading(&spline.piece_flat(0, times[0]), 1.0), heading(&spline.piece_flat(n - 1, times[n]), -1.0)];
        Ok(spline)
    }

    /// The waypoint times `t₀ < … < tₙ`, s.
    pub fn times(&self) -> &[f64] {
        &self.knots
    }

    /// `t₀`, s.
    pub fn start_time(&self) -> f64 {
        self.knots[0]
    }

    /// `tₙ`, s.
    pub fn end_time(&self) -> f64 {
        self.knots[self.knots.len() - 1]
    }

    /// The curve and its first three derivatives at `t` (s). On `[t₀, tₙ]` these are the piecewise
    /// cubic's (at a knot, the piece that starts there); outside, the end point with all
    /// derivatives zero (the reference stands still).
    pub fn flat(&self, t: f64) -> FlatOutput {
        match self.outside(t) {
            Some(end) => FlatOutput { p: self.ends[end], d1: [0.0; 2], d2: [0.0; 2], d3: [0.0; 2] },
            None => self.piece_flat(self.piece(t), t),
        }
    }

    /// `Some(0)` before `t₀`, `Some(1)` after `tₙ`, `None` on `[t₀, tₙ]` (and for NaN, which then
    /// propagates into the result).
    fn outside(&self, t: f64) -> Option<usize> {
        if t < self.start_time() {
            Some(0)
        } else if t > self.end_time() {
            Some(1)
        } else {
            None
        }
    }

    /// The piece that holds `t ∈ [t₀, tₙ]`: the last `i` with `tᵢ ≤ t`, at most `n − 1`.
    fn piece(&self, t: f64) -> usize {
        self.knots[1..self.knots.len() - 1].partition_point(|&k| k <= t)
    }

    /// Piece `i` evaluated at `t` (extrapolated if `t` lies outside it).
    fn piece_flat(&self, i: usize, t: f64) -> FlatOutput {
        let tau = t - self.knots[i];
        let mut f = FlatOutput { p: [0.0; 2], d1: [0.0; 2], d2: [0.0; 2], d3: [0.0; 2] };
        for (k, &[c0, c1, c2, c3]) in self.coeffs[i].iter().enumerate() {
            f.p[k] = c0 + tau * (c1 + tau * (c2 + tau * c3));
            f.d1[k] = c1 + tau * (2.0 * c2 + 3.0 * tau * c3);
            f.d2[k] = 2.0 * c2 + 6.0 * tau * c3;
            f.d3[k] = 6.0 * c3;
        }
        f
    }
}

impl Reference for WaypointSpline {
    fn eval(&self, t: f64) -> RefPoint {
        if let Some(end) = self.outside(t) {
            let [x, y] = self.ends[end];
            return RefPoint { pose: Pose::new(x, y, self.end_headings[end]), ..RefPoint::default() };
        }
        let f = self.piece_flat(self.piece(t), t);
        let mut r = f.to_reference();
        if r.v == 0.0 {
            // A stop: the limit heading of the motion after it, or before it at the last knot.
            r.pose.theta = heading(&f, if t >= self.end_time() { -1.0 } else { 1.0 });
        }
        r
    }
}

/// The direction of motion at a curve point, rad: of `(ẋ, ẏ)` if nonzero, else its one-sided limit
/// (`side = +1` after the point, `−1` before it): of `side·(ẍ, ÿ)`, else of `(x⃛, y⃛)`, else 0.
fn heading(f: &FlatOutput, side: f64) -> f64 {
    let nonzero = |v: [f64; 2]| v != [0.0, 0.0];
    let [x, y] = [f.d1, f.d2.map(|a| side * a), f.d3].into_iter().find(|&v| nonzero(v)).unwrap_or([0.0; 2]);
    libm::atan2(y, x)
}

fn sub(p: [f64; 2], q: [f64; 2]) -> [f64; 2] {
    [p[0] - q[0], p[1] - q[1]]
}

fn validate(times: &[f64], xs: &[f64], ys: &[f64], start: EndCondition, end: EndCondition) -> Result<(), SplineError> {
    if times.len() != xs.len() || times.len() != ys.len() {
        return Err(SplineError::LengthMismatch { times: times.len(), xs: xs.len(), ys: ys.len() });
    }
    if times.len() < MIN_WAYPOINTS {
        return Err(SplineError::TooFewWaypoints { got: times.len() });
    }
    for (index, ((&t, &x), &y)) in times.iter().zip(xs).zip(ys).enumerate() {
        if let Some((name, value)) = [("t", t), ("x", x), ("y", y)].into_iter().find(|(_, v)| !v.is_finite()) {
            return Err(SplineError::NonFinite { index, name, value });
        }
        if index > 0 && t <= times[index - 1] {
            return Err(SplineError::NotIncreasing { index, prev: times[index - 1], t });
        }
    }
    for (which, cond) in [("start", start), ("end", end)] {
        if let EndCondition::Clamped(v) = cond {
            if let Some((component, value)) = [("ẋ", v[0]), ("ẏ", v[1])].into_iter().find(|(_, v)| !v.is_finite()) {
                return Err(SplineError::NonFiniteVelocity { end: which, component, value });
            }
        }
    }
    Ok(())
}

/// Solves the tridiagonal system `a[i] u[i−1] + b[i] u[i] + c[i] u[i+1] = d[i]` (`a[0]` and
/// `c[last]` unused) for two right-hand sides at once by the Thomas algorithm (Gaussian
/// elimination without pivoting; stable for diagonally dominant rows). `d` becomes the solution,
/// `c` is overwritten.
fn solve_tridiagonal(a: &[f64], b: &[f64], c: &mut [f64], d: &mut [[f64; 2]]) {
    let n = b.len();
    c[0] /= b[0];
    d[0] = d[0].map(|x| x / b[0]);
    for i in 1..n {
        let pivot = b[i] - a[i] * c[i - 1];
        c[i] /= pivot;
        d[i] = [0, 1].map(|k| (d[i][k] - a[i] * d[i - 1][k]) / pivot);
    }
    for i in (0..n - 1).rev() {
        d[i] = [0, 1].map(|k| d[i][k] - c[i] * d[i + 1][k]);
    }
}

/// The C² spline through `[t, x, y]` waypoints.
pub fn waypoint_spline(points: &[[f64; 3]]) -> Result<WaypointSpline, SplineError> {
    let t: Vec<f64> = points.iter().map(|p| p[0]).collect();
    let x: Vec<f64> = points.iter().map(|p| p[1]).collect();
    let y: Vec<f64> = points.iter().map(|p| p[2]).collect();
    WaypointSpline::new(&t, &x, &y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;
    use proptest::prelude::*;
    use wmr_core::wrap_angle;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
        assert!(close(a, b, tol), "{what}: {a} vs {b}");
    }

    /// Left limit (end of piece i − 1) and right limit (start of piece i) at knot i.
    fn limits(s: &WaypointSpline, i: usize) -> (FlatOutput, FlatOutput) {
        let t = s.knots[i];
        (s.piece_flat(i - 1, t), s.piece_flat(i, t))
    }

    fn uneven() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let t = vec![0.0, 0.7, 1.5, 1.9, 3.2, 4.0, 5.5];
        let x = vec![0.0, 1.0, 1.5, 1.4, 2.5, 3.0, 2.0];
        let y = vec![0.0, 0.2, 0.9, 1.6, 2.0, 3.1, 4.0];
        (t, x, y)
    }

    const CONDITIONS: [EndCondition; 4] =
        [EndCondition::NotAKnot, EndCondition::Natural, EndCondition::Clamped([0.5, -0.2]), EndCondition::Clamped([0.0, 0.0])];

    #[test]
    fn passes_through_every_waypoint() {
        let (t, x, y) = uneven();
        for start in CONDITIONS {
            for end in CONDITIONS {
                let s = WaypointSpline::with_end_conditions(&t, &x, &y, start, end).unwrap();
                for i in 0..t.len() {
                    let r = s.eval(t[i]);
                    assert!((r.pose.x - x[i]).abs() < 1e-12 && (r.pose.y - y[i]).abs() < 1e-12, "{start:?}/{end:?} waypoint {i}");
                }
            }
        }
    }

    #[test]
    fn first_and_second_derivatives_and_curvature_are_continuous_at_knots() {
        let (t, x, y) = uneven();
        for start in CONDITIONS {
            for end in CONDITIONS {
                let s = WaypointSpline::with_end_conditions(&t, &x, &y, start, end).unwrap();
                for i in 1..t.len() - 1 {
                    let (l, r) = limits(&s, i);
                    for k in 0..2 {
                        assert!((l.p[k] - r.p[k]).abs() < 1e-9, "p at knot {i}");
                        assert!((l.d1[k] - r.d1[k]).abs() < 1e-9, "d1 at knot {i}: {l:?} vs {r:?}");
                        assert!((l.d2[k] - r.d2[k]).abs() < 1e-9, "d2 at knot {i}: {l:?} vs {r:?}");
                    }
                    let (rl, rr) = (l.to_reference(), r.to_reference());
                    assert!((rl.omega / rl.v - rr.omega / rr.v).abs() < 1e-9, "curvature at knot {i}");
                    assert!((rl.v_dot - rr.v_dot).abs() < 1e-9, "v̇ at knot {i}");
                }
            }
        }
    }

    #[test]
    fn end_conditions_hold() {
        let (t, x, y) = uneven();
        let n = t.len() - 1;
        let s = WaypointSpline::with_end_conditions(&t, &x, &y, EndCondition::Natural, EndCondition::Natural).unwrap();
        assert!(s.piece_flat(0, t[0]).d2.iter().chain(&s.piece_flat(n - 1, t[n]).d2).all(|a| a.abs() < 1e-12));
        let (v0, vn) = ([0.5, -0.2], [-1.0, 2.0]);
        let s = WaypointSpline::with_end_conditions(&t, &x, &y, EndCondition::Clamped(v0), EndCondition::Clamped(vn)).unwrap();
        let (f0, fnn) = (s.piece_flat(0, t[0]), s.piece_flat(n - 1, t[n]));
        for k in 0..2 {
            assert!((f0.d1[k] - v0[k]).abs() < 1e-12 && (fnn.d1[k] - vn[k]).abs() < 1e-12);
        }
        let s = WaypointSpline::new(&t, &x, &y).unwrap();
        for i in [1, n - 1] {
            let (l, r) = limits(&s, i);
            for k in 0..2 {
                assert!((l.d3[k] - r.d3[k]).abs() < 1e-9, "not-a-knot: x⃛ continuous at knot {i}");
            }
        }
        // Interior knots are real knots: the third derivative does jump there.
        let (l, r) = limits(&s, 3);
        assert!((l.d3[0] - r.d3[0]).abs() > 1e-3);
    }

    /// Central differences of the pose and of (v, ω) against the analytic rates, between knots.
    #[test]
    fn eval_rates_match_central_differences() {
        let (t, x, y) = uneven();
        for (start, end) in [(EndCondition::NotAKnot, EndCondition::NotAKnot), (EndCondition::Natural, EndCondition::Clamped([1.0, 0.5]))] {
            let s = WaypointSpline::with_end_conditions(&t, &x, &y, start, end).unwrap();
            let h = 1e-6;
            for w in t.windows(2) {
                for frac in [0.1, 0.37, 0.5, 0.81, 0.95] {
                    let tt = w[0] + frac * (w[1] - w[0]);
                    let (p, a, b) = (s.eval(tt), s.eval(tt + h), s.eval(tt - h));
                    let d = |fa: f64, fb: f64| (fa - fb) / (2.0 * h);
                    let (sn, cs) = p.pose.theta.sin_cos();
                    assert_close(d(a.pose.x, b.pose.x), p.v * cs, 1e-6, "ẋ = v cos θ");
                    assert_close(d(a.pose.y, b.pose.y), p.v * sn, 1e-6, "ẏ = v sin θ");
                    assert_close(wrap_angle(a.pose.theta - b.pose.theta) / (2.0 * h), p.omega, 1e-5, "θ̇ = ω");
                    assert_close(d(a.v, b.v), p.v_dot, 1e-5, "v̇");
                    assert_close(d(a.omega, b.omega), p.omega_dot, 1e-5, "ω̇");
                }
            }
        }
    }

    #[test]
    fn not_a_knot_reproduces_a_cubic() {
        let px = |t: f64| [1.0 + 2.0 * t - 0.5 * t * t + 0.1 * t * t * t, 2.0 - t + 0.3 * t * t, 6.0 * 0.1];
        let py = |t: f64| [-1.0 + 0.3 * t + 0.2 * t * t - 0.05 * t * t * t, 0.3 + 0.4 * t - 0.15 * t * t, -6.0 * 0.05];
        let t = [0.0, 0.4, 1.5, 2.0, 3.7, 4.1, 6.0];
        let (x, y): (Vec<f64>, Vec<f64>) = t.iter().map(|&t| (px(t)[0], py(t)[0])).unzip();
        let exact_ends = (EndCondition::Clamped([px(0.0)[1], py(0.0)[1]]), EndCondition::Clamped([px(6.0)[1], py(6.0)[1]]));
        for (start, end) in [(EndCondition::NotAKnot, EndCondition::NotAKnot), exact_ends] {
            let s = WaypointSpline::with_end_conditions(&t, &x, &y, start, end).unwrap();
            for k in 0..=600 {
                let tt = k as f64 * 0.01;
                let f = s.flat(tt);
                let (ex, ey) = (px(tt), py(tt));
                assert!((f.p[0] - ex[0]).abs() < 1e-12 && (f.p[1] - ey[0]).abs() < 1e-12, "{start:?}: p at {tt}");
                assert!((f.d1[0] - ex[1]).abs() < 1e-10 && (f.d1[1] - ey[1]).abs() < 1e-10, "{start:?}: d1 at {tt}");
                assert!((f.d3[0] - ex[2]).abs() < 1e-9 && (f.d3[1] - ey[2]).abs() < 1e-9, "{start:?}: d3 at {tt}");
            }
        }
    }

    #[test]
    fn three_not_a_knot_waypoints_give_the_parabola() {
        let p = |t: f64| 0.5 - t + 0.75 * t * t;
        let t = [0.0, 0.3, 2.0];
        let s = WaypointSpline::new(&t, &t.map(p), &[0.0, 0.3, 2.0]).unwrap();
        for k in 0..=20 {
            let tt = k as f64 * 0.1;
            let f = s.flat(tt);
            assert!((f.p[0] - p(tt)).abs() < 1e-12 && (f.d2[0] - 1.5).abs() < 1e-12 && f.d3[0].abs() < 1e-12);
            assert!((f.p[1] - tt).abs() < 1e-12);
        }
    }

    /// Waypoints on a line at constant speed (uneven time steps): every end condition that is
    /// consistent with the line gives v_r constant and ω_r = 0; two waypoints give the line too.
    #[test]
    fn line_at_constant_speed_is_reproduced() {
        let (speed, heading) = (0.8, 2.4);
        let (sn, cs) = f64::sin_cos(heading);
        let t = [0.0, 0.5, 1.7, 2.0, 4.0];
        let x: Vec<f64> = t.iter().map(|&t| 1.0 + speed * cs * t).collect();
        let y: Vec<f64> = t.iter().map(|&t| -2.0 + speed * sn * t).collect();
        let clamped = EndCondition::Clamped([speed * cs, speed * sn]);
        for (t, x, y) in [(&t[..], &x[..], &y[..]), (&t[..2], &x[..2], &y[..2])] {
            for cond in [EndCondition::NotAKnot, EndCondition::Natural, clamped] {
                let s = WaypointSpline::with_end_conditions(t, x, y, cond, cond).unwrap();
                for k in 0..=40 {
                    let r = s.eval(k as f64 * 0.1 * t[t.len() - 1] / 4.0);
                    assert!((r.v - speed).abs() < 1e-12, "{cond:?}: v = {}", r.v);
                    assert!(r.omega.abs() < 1e-12 && r.v_dot.abs() < 1e-12 && r.omega_dot.abs() < 1e-12, "{cond:?}: {r:?}");
                    assert!((r.pose.theta - heading).abs() < 1e-12);
                }
            }
        }
    }

    /// Two and a half laps around the origin: θ crosses ±π several times and the wrapped step of
    /// θ stays small everywhere; the heading is the tangent of the loop.
    #[test]
    fn heading_is_consistent_across_pi() {
        let t: Vec<f64> = (0..40).map(|i| 0.5 * i as f64).collect();
        let x: Vec<f64> = t.iter().map(|&t| 2.0 * (0.8 * t).cos()).collect();
        let y: Vec<f64> = t.iter().map(|&t| 2.0 * (0.8 * t).sin()).collect();
        let s = WaypointSpline::new(&t, &x, &y).unwrap();
        let (mut prev, mut crossings) = (s.eval(0.0).pose.theta, 0);
        for k in 1..=1950 {
            let tt = k as f64 * 0.01;
            let th = s.eval(tt).pose.theta;
            if (th - prev).abs() > PI {
                crossings += 1;
            }
            assert!(wrap_angle(th - prev).abs() < 0.012, "θ step at {tt}: {prev} → {th}");
            assert!(wrap_angle(th - (0.8 * tt + PI / 2.0)).abs() < 0.05, "tangent at {tt}");
            prev = th;
        }
        assert!(crossings >= 2, "{crossings} crossings of ±π");
    }

    #[test]
    fn outside_the_interval_the_reference_holds_the_end_pose_and_heading() {
        let (t, x, y) = uneven();
        let s = WaypointSpline::new(&t, &x, &y).unwrap();
        for (tt, end) in [(-3.0, 0.0), (t[0] - 1e-9, 0.0), (100.0, 5.5), (5.5 + 1e-9, 5.5)] {
            let (r, at) = (s.eval(tt), s.eval(end));
            assert_eq!([r.v, r.omega, r.v_dot, r.omega_dot], [0.0; 4]);
            assert!((r.pose.x - at.pose.x).abs() < 1e-12 && (r.pose.y - at.pose.y).abs() < 1e-12);
            assert!((r.pose.theta - at.pose.theta).abs() < 1e-12 && r.pose.theta != 0.0);
            let f = s.flat(tt);
            assert_eq!((f.d1, f.d2, f.d3), ([0.0; 2], [0.0; 2], [0.0; 2]));
        }
        assert!(s.eval(f64::NAN).pose.x.is_nan());
    }

    /// Starting and ending at rest along +y: where v_r = 0 the heading is the limit of the direction
    /// of motion (π/2), not the 0 that the flatness map returns for a stop.
    #[test]
    fn heading_at_rest_is_the_limit_of_the_motion() {
        let rest = EndCondition::Clamped([0.0, 0.0]);
        let s = WaypointSpline::with_end_conditions(&[0.0, 1.0, 2.0], &[0.0; 3], &[0.0, 1.0, 2.0], rest, rest).unwrap();
        for tt in [-1.0, 0.0, 2.0, 3.0] {
            let r = s.eval(tt);
            assert_eq!(r.v, 0.0);
            assert!((r.pose.theta - PI / 2.0).abs() < 1e-12, "θ at {tt}: {}", r.pose.theta);
        }
        assert!((s.eval(1e-3).pose.theta - PI / 2.0).abs() < 1e-9);
        // Backing into the end point along −x: the heading before the stop is π, not 0.
        let s = WaypointSpline::with_end_conditions(&[0.0, 1.0, 2.0], &[2.0, 1.0, 0.0], &[0.0; 3], EndCondition::NotAKnot, rest).unwrap();
        assert!((wrap_angle(s.eval(2.0).pose.theta - PI)).abs() < 1e-12 && (wrap_angle(s.eval(9.0).pose.theta - PI)).abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_offending_waypoint_and_value() {
        let msg = |r: Result<WaypointSpline, SplineError>| r.unwrap_err().to_string();
        let e = WaypointSpline::new(&[0.0, 1.0], &[0.0], &[0.0, 1.0]).unwrap_err();
        assert_eq!(e, SplineError::LengthMismatch { times: 2, xs: 1, ys: 2 });
        assert!(e.to_string().contains("2, 1 and 2"), "{e}");
        let e = msg(WaypointSpline::new(&[0.0], &[0.0], &[0.0]));
        assert!(e.contains("at least 2") && e.contains("got 1"), "{e}");
        let e = msg(WaypointSpline::new(&[], &[], &[]));
        assert!(e.contains("got 0"), "{e}");
        let e = WaypointSpline::new(&[0.0, 1.0, 2.0], &[0.0, 1.0, f64::NAN], &[0.0, 1.0, 2.0]).unwrap_err();
        assert!(matches!(e, SplineError::NonFinite { index: 2, name: "x", .. }));
        assert!(e.to_string().contains("waypoint 2: x = NaN"), "{e}");
        let e = msg(WaypointSpline::new(&[0.0, f64::INFINITY], &[0.0, 1.0], &[0.0, 1.0]));
        assert!(e.contains("waypoint 1: t = inf is not finite"), "{e}");
        let e = msg(WaypointSpline::new(&[0.0, 1.0, 2.0], &[0.0, 1.0, 2.0], &[0.0, f64::NEG_INFINITY, 2.0]));
        assert!(e.contains("waypoint 1: y = -inf"), "{e}");
        let e = WaypointSpline::new(&[0.0, 1.2, 1.0, 3.0], &[0.0; 4], &[0.0, 1.0, 2.0, 3.0]).unwrap_err();
        assert_eq!(e, SplineError::NotIncreasing { index: 2, prev: 1.2, t: 1.0 });
        assert!(e.to_string().contains("waypoint 2: t = 1 is not greater than the previous t = 1.2 (waypoint 1)"), "{e}");
        let e = msg(WaypointSpline::new(&[0.0, 1.0, 1.0], &[0.0; 3], &[0.0, 1.0, 2.0]));
        assert!(e.contains("waypoint 2: t = 1 is not greater"), "{e}");
        let (t, x, y) = uneven();
        let e = msg(WaypointSpline::with_end_conditions(&t, &x, &y, EndCondition::Natural, EndCondition::Clamped([0.0, f64::NAN])));
        assert!(e.contains("end velocity: ẏ = NaN"), "{e}");
    }

    fn waypoints() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<f64>)> {
        (2usize..12).prop_flat_map(|n| {
            (prop::collection::vec(0.05f64..3.0, n - 1), prop::collection::vec(-10.0f64..10.0, n), prop::collection::vec(-10.0f64..10.0, n))
                .prop_map(|(steps, x, y)| {
                    let t = std::iter::once(-1.0).chain(steps.iter().scan(-1.0, |t, h| {
                        *t += h;
                        Some(*t)
                    }));
                    (t.collect(), x, y)
                })
        })
    }

    fn condition() -> impl Strategy<Value = EndCondition> {
        prop_oneof![
            Just(EndCondition::NotAKnot),
            Just(EndCondition::Natural),
            (-3.0f64..3.0, -3.0f64..3.0).prop_map(|(a, b)| EndCondition::Clamped([a, b])),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Any valid waypoints, any end conditions: interpolation and C² continuity.
        #[test]
        fn interpolates_and_is_c2((t, x, y) in waypoints(), start in condition(), end in condition()) {
            let s = WaypointSpline::with_end_conditions(&t, &x, &y, start, end).unwrap();
            for i in 0..t.len() {
                let f = s.flat(t[i]);
                prop_assert!(close(f.p[0], x[i], 1e-10) && close(f.p[1], y[i], 1e-10), "waypoint {}: {:?}", i, f);
            }
            for i in 1..t.len() - 1 {
                let (l, r) = limits(&s, i);
                for k in 0..2 {
                    prop_assert!(close(l.d1[k], r.d1[k], 1e-9), "d1 at knot {}: {:?} vs {:?}", i, l, r);
                    prop_assert!(close(l.d2[k], r.d2[k], 1e-9), "d2 at knot {}: {:?} vs {:?}", i, l, r);
                }
            }
        }
    }
}
