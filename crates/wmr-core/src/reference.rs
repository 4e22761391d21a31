//! Reference trajectories (§6).
//!
//! A reference gives the posture `q_r = (x_r, y_r, θ_r)`, the velocities `(v_r, ω_r)` and their
//! derivatives `(v̇_r, ω̇_r)` at any time. Analytic curves go through the differential flatness
//! of the unicycle: from a planar curve `(x(t), y(t))` and its first three derivatives,
//!
//! ```text
//! v_r = √(ẋ² + ẏ²)            θ_r = atan2(ẏ, ẋ)          v̇_r = (ẋẍ + ẏÿ)/v_r
//! ω_r = (ẋÿ − ẏẍ)/v_r²        ω̇_r = (ẋy⃛ − ẏx⃛)/v_r² − 2(ẋÿ − ẏẍ)(ẋẍ + ẏÿ)/v_r⁴
//! v̈_r = (ẍ² + ÿ² + ẋx⃛ + ẏy⃛)/v_r − (ẋẍ + ẏÿ)²/v_r³
//! ```
//!
//! Waypoint splines and sampled CSV poses, which need storage, live in `wmr-sim`.

use crate::kinematics::Pose;
use crate::real::{self, Real};

/// The reference at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefPoint<T: Real = f64> {
    /// Reference posture; `theta` is in (−π, π] for flat curves (only differences matter).
    pub pose: Pose<T>,
    /// `v_r`, m/s.
    pub v: T,
    /// `ω_r`, rad/s.
    pub omega: T,
    /// `v̇_r`, m/s².
    pub v_dot: T,
    /// `ω̇_r`, rad/s².
    pub omega_dot: T,
    /// `v̈_r`, m/s³: with the fields above it gives the curve's jerk, which laws that
    /// linearise the position outputs need (dynamic feedback linearisation).
    pub v_ddot: T,
}

/// Anything that gives a reference at time `t` (s).
pub trait Reference<T: Real = f64> {
    /// The reference at time `t`, s.
    fn eval(&self, t: T) -> RefPoint<T>;
}

impl<T: Real, R: Reference<T> + ?Sized> Reference<T> for &R {
    #[inline]
    fn eval(&self, t: T) -> RefPoint<T> {
        (**self).eval(t)
    }
}

/// Position and its first three time derivatives of a planar curve at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatOutput<T: Real = f64> {
    /// `(x, y)`, m.
    pub p: [T; 2],
    /// `(ẋ, ẏ)`, m/s.
    pub d1: [T; 2],
    /// `(ẍ, ÿ)`, m/s².
    pub d2: [T; 2],
    /// `(x⃛, y⃛)`, m/s³.
    pub d3: [T; 2],
}

impl<T: Real> FlatOutput<T> {
    /// The unicycle reference of this curve point (flatness formulas in the module docs). At a
    /// point where the curve stops (`v_r = 0`) heading and yaw rate are undefined: they are
    /// returned as 0 and the caller should avoid such points.
    pub fn to_reference(&self) -> RefPoint<T> {
        let [xd, yd] = self.d1;
        let [xdd, ydd] = self.d2;
        let [xddd, yddd] = self.d3;
        let v2 = xd * xd + yd * yd;
        let v = real::sqrt(v2);
        if v2 == T::zero() {
            return RefPoint { pose: Pose::new(self.p[0], self.p[1], T::zero()), ..RefPoint::default() };
        }
        let cross = xd * ydd - yd * xdd;
        let dot = xd * xdd + yd * ydd;
        RefPoint {
            pose: Pose::new(self.p[0], self.p[1], real::atan2(yd, xd)),
            v,
            omega: cross / v2,
            v_dot: dot / v,
            omega_dot: (xd * yddd - yd * xddd) / v2 - T::of(2.0) * cross * dot / (v2 * v2),
            v_ddot: (xdd * xdd + ydd * ydd + xd * xddd + yd * yddd) / v - dot * dot / (v2 * v),
        }
    }
}

/// A straight line at constant speed from `start`, heading `heading`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line<T: Real = f64> {
    /// Position at t = 0, m.
    pub start: [T; 2],
    /// Direction of travel, rad.
    pub heading: T,
    /// Speed, m/s (> 0).
    pub speed: T,
}

impl<T: Real> Reference<T> for Line<T> {
    #[inline]
    fn eval(&self, t: T) -> RefPoint<T> {
        let (s, c) = real::sincos(self.heading);
        line_point(self, t, s, c, crate::wrap_angle(self.heading))
    }
}

/// The line's point at `t` from its heading's `sin`, `cos` and wrapped value (the one formula
/// of [`Line`] and [`PreparedLine`]).
#[inline(always)]
fn line_point<T: Real>(l: &Line<T>, t: T, s: T, c: T, theta: T) -> RefPoint<T> {
    RefPoint {
        pose: Pose::new(l.start[0] + l.speed * t * c, l.start[1] + l.speed * t * s, theta),
        v: l.speed,
        omega: T::zero(),
        v_dot: T::zero(),
        omega_dot: T::zero(),
        v_ddot: T::zero(),
    }
}

/// A [`Line`] with its heading's sine, cosine and wrapped value computed once, for a run loop
/// that evaluates it at every tick: [`eval`](Reference::eval) returns exactly (bit for bit)
/// what `Line::eval` returns, without the per-tick `sincos`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedLine<T: Real = f64> {
    line: Line<T>,
    sin: T,
    cos: T,
    theta: T,
}

impl<T: Real> PreparedLine<T> {
    /// Prepares `line`.
    pub fn new(line: Line<T>) -> Self {
        let (sin, cos) = real::sincos(line.heading);
        Self { line, sin, cos, theta: crate::wrap_angle(line.heading) }
    }

    /// The line.
    pub fn line(&self) -> &Line<T> {
        &self.line
    }
}

impl<T: Real> From<Line<T>> for PreparedLine<T> {
    fn from(line: Line<T>) -> Self {
        Self::new(line)
    }
}

impl<T: Real> Reference<T> for PreparedLine<T> {
    #[inline(always)]
    fn eval(&self, t: T) -> RefPoint<T> {
        line_point(&self.line, t, self.sin, self.cos, self.theta)
    }
}

/// A circle at constant speed: `p(t) = c + R (cos φ(t), sin φ(t))`, `φ(t) = φ₀ ± (v/R) t`
/// (counter-clockwise for `clockwise = false`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle<T: Real = f64> {
    /// Centre, m.
    pub centre: [T; 2],
    /// Radius R, m (> 0).
    pub radius: T,
    /// Speed along the circle, m/s (> 0).
    pub speed: T,
    /// Polar angle φ₀ of the start point about the centre, rad.
    pub start_angle: T,
    /// Direction of travel.
    pub clockwise: bool,
}

impl<T: Real> Circle<T> {
    /// The curve and its derivatives at time t.
    pub fn flat(&self, t: T) -> FlatOutput<T> {
        let rate = if self.clockwise { -self.speed / self.radius } else { self.speed / self.radius };
        let (s, c) = real::sincos(self.start_angle + rate * t);
        let r = self.radius;
        let (w, w2, w3) = (rate, rate * rate, rate * rate * rate);
        FlatOutput {
            p: [self.centre[0] + r * c, self.centre[1] + r * s],
            d1: [-r * w * s, r * w * c],
            d2: [-r * w2 * c, -r * w2 * s],
            d3: [r * w3 * s, -r * w3 * c],
        }
    }
}

impl<T: Real> Reference<T> for Circle<T> {
    #[inline]
    fn eval(&self, t: T) -> RefPoint<T> {
        self.flat(t).to_reference()
    }
}

/// A figure-eight (lemniscate of Gerono, time-parametrised): `x = c_x + A sin Ωt`,
/// `y = c_y + (A/2) sin 2Ωt`. Its speed never vanishes, so the reference is smooth everywhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FigureEight<T: Real = f64> {
    /// Centre, m.
    pub centre: [T; 2],
    /// Half-width A, m (> 0).
    pub amplitude: T,
    /// Angular frequency Ω, rad/s (> 0); one lap takes 2π/Ω.
    pub frequency: T,
}

impl<T: Real> FigureEight<T> {
    /// The curve and its derivatives at time t.
    pub fn flat(&self, t: T) -> FlatOutput<T> {
        let a = self.amplitude;
        let w = self.frequency;
        let (s1, c1) = real::sincos(w * t);
        let (s2, c2) = real::sincos(T::of(2.0) * w * t);
        FlatOutput {
            p: [self.centre[0] + a * s1, self.centre[1] + T::of(0.5) * a * s2],
            d1: [a * w * c1, a * w * c2],
            d2: [-a * w * w * s1, -T::of(2.0) * a * w * w * s2],
            d3: [-a * w * w * w * c1, -T::of(4.0) * a * w * w * w * c2],
        }
    }
}

impl<T: Real> Reference<T> for FigureEight<T> {
    #[inline]
    fn eval(&self, t: T) -> RefPoint<T> {
        self.flat(t).to_reference()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wrap_angle;

    fn check_derivatives(r: &dyn Reference, t0: f64, t1: f64) {
        let h = 1e-5;
        let mut t = t0;
        while t < t1 {
            let p = r.eval(t);
            let (a, b) = (r.eval(t + h), r.eval(t - h));
            let xd = (a.pose.x - b.pose.x) / (2.0 * h);
            let yd = (a.pose.y - b.pose.y) / (2.0 * h);
            let thd = wrap_angle(a.pose.theta - b.pose.theta) / (2.0 * h);
            let vd = (a.v - b.v) / (2.0 * h);
            let wd = (a.omega - b.omega) / (2.0 * h);
            let vdd = (a.v_dot - b.v_dot) / (2.0 * h);
            let (s, c) = libm::sincos(p.pose.theta);
            assert!((xd - p.v * c).abs() < 1e-6, "ẋ at {t}");
            assert!((yd - p.v * s).abs() < 1e-6, "ẏ at {t}");
            assert!((thd - p.omega).abs() < 1e-6, "θ̇ at {t}: {thd} vs {}", p.omega);
            assert!((vd - p.v_dot).abs() < 1e-6, "v̇ at {t}: {vd} vs {}", p.v_dot);
            assert!((wd - p.omega_dot).abs() < 1e-6, "ω̇ at {t}: {wd} vs {}", p.omega_dot);
            assert!((vdd - p.v_ddot).abs() < 1e-6, "v̈ at {t}: {vdd} vs {}", p.v_ddot);
            t += 0.173;
        }
    }

    #[test]
    fn prepared_line_is_bitwise_line() {
        for (i, heading) in
            [0.0, -0.0, 0.6, core::f64::consts::FRAC_PI_4, 2.5, -3.0, 7.0, -12.5, core::f64::consts::PI, -core::f64::consts::PI]
                .into_iter()
                .enumerate()
        {
            let l = Line { start: [1.0 + i as f64, -2.0], heading, speed: 0.7 };
            let p = PreparedLine::new(l);
            for k in 0..2000 {
                let t = k as f64 * 0.013;
                let (a, b) = (l.eval(t), p.eval(t));
                for (x, y) in [
                    (a.pose.x, b.pose.x),
                    (a.pose.y, b.pose.y),
                    (a.pose.theta, b.pose.theta),
                    (a.v, b.v),
                    (a.omega, b.omega),
                    (a.v_dot, b.v_dot),
                    (a.omega_dot, b.omega_dot),
                    (a.v_ddot, b.v_ddot),
                ] {
                    assert_eq!(x.to_bits(), y.to_bits(), "heading {heading}, t {t}");
                }
            }
        }
    }

    #[test]
    fn analytic_derivatives_match_central_differences() {
        check_derivatives(&Line { start: [1.0, -2.0], heading: 2.5, speed: 0.7 }, 0.0, 10.0);
        check_derivatives(&Circle { centre: [0.5, 0.5], radius: 2.0, speed: 0.6, start_angle: -1.0, clockwise: false }, 0.0, 30.0);
        check_derivatives(&Circle { centre: [0.0, 0.0], radius: 1.5, speed: 0.4, start_angle: 0.3, clockwise: true }, 0.0, 30.0);
        check_derivatives(&FigureEight { centre: [0.0, 0.0], amplitude: 2.0, frequency: 0.25 }, 0.0, 30.0);
    }

    #[test]
    fn circle_heading_is_tangent_and_crosses_pi() {
        let c = Circle { centre: [0.0, 0.0], radius: 1.0, speed: 1.0, start_angle: 0.0, clockwise: false };
        let mut crossed = false;
        let mut prev = c.eval(0.0).pose.theta;
        for k in 1..700 {
            let th = c.eval(k as f64 * 0.01).pose.theta;
            if (th - prev).abs() > core::f64::consts::PI {
                crossed = true;
            }
            // The wrapped step stays small even where the raw value jumps by 2π.
            assert!(wrap_angle(th - prev).abs() < 0.011);
            prev = th;
        }
        assert!(crossed, "a full lap must cross ±π");
    }
}
