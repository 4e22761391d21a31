//! A dense, strictly convex quadratic programme solver for small problems (the MPC's QP):
//! the dual active-set method of Goldfarb & Idnani, warm-started from the previous solution's
//! active set, no_std, allocation-free, generic over the scalar.
//!
//! **Problem.** `min ½ xᵀ H x + fᵀ x` over `x ∈ ℝⁿ` subject to simple bounds `lb ≤ x ≤ ub` and
//! `m` two-sided rows `lo ≤ A x ≤ hi` (`±∞` for a side that is absent), with `H` symmetric
//! positive definite. The data sit in one buffer of reals (the caller's: a `Vec` on the
//! host, an array in a static on a micro-controller; its length is [`real_len`]) and are
//! written through [`DenseQp::data_mut`]; `H` is given by its lower triangle, row by row
//! (packed, `n(n+1)/2` numbers: `H₀₀, H₁₀, H₁₁, H₂₀, …`) — the same numbers, in the same order,
//! as the upper triangle column by column that sparse solvers (clarabel's CSC) take.
//!
//! **Method** (D. Goldfarb, A. Idnani, "A numerically stable dual method for solving strictly
//! convex quadratic programs", *Math. Programming* 27 (1983) 1–33; the factorisation updates as
//! in Powell's and Turlach's `quadprog`). With `H = L Lᵀ` (Cholesky) and `J = L⁻ᵀ`, so that
//! `Jᵀ H J = I`, the solver keeps the active constraints' normals `N` in the factorised form
//! `Jᵀ N = [R; 0]` (`R` upper triangular; `J` updated by Givens rotations). It starts from a
//! dual-feasible point — the unconstrained minimiser `−H⁻¹ f`, or the minimiser on the
//! previous solve's active set when all its multipliers are ≥ 0 (the **warm start**) — and
//! adds the most violated constraint at each step, taking the step in primal and dual space
//! that keeps the multipliers ≥ 0 and dropping a constraint whose multiplier reaches 0. Every
//! step raises the dual objective, so no active set repeats and the method ends in finitely
//! many steps: with the optimum (all constraints within [`QpSettings::feasibility_tol`]), or
//! with a proof of infeasibility (a violated constraint that no step of the multipliers can
//! satisfy: [`QpStatus::Infeasible`]).
//!
//! Each step costs `O(n²)` (one `Jᵀ n_p`, one triangular solve with `R`, at most `n` rotations
//! of `J`'s columns); the factorisation `O(n³/3)` per solve, since `H` changes with the
//! reference. Constraint `k` of the `2(n + m)` is side `k mod 2` (0 lower, 1 upper) of bound or
//! row `⌊k/2⌋` (bounds first).
//!
//! ```
//! use wmr_core::qp::{real_len, index_len, DenseQp, QpStatus};
//! // min ½(x₀² + x₁²) − x₀ − x₁ subject to x₀ + x₁ ≤ 1: the optimum is (½, ½).
//! let (n, m) = (2, 1);
//! let mut qp = DenseQp::<f64, _, _>::new(n, m, vec![0.0; real_len(n, m)], vec![0; index_len(n)]).unwrap();
//! let d = qp.data_mut();
//! d.h.copy_from_slice(&[1.0, 0.0, 1.0]); // H₀₀, H₁₀, H₁₁
//! d.f.copy_from_slice(&[-1.0, -1.0]);
//! d.lb.fill(f64::NEG_INFINITY);
//! d.ub.fill(f64::INFINITY);
//! d.a.copy_from_slice(&[1.0, 1.0]);
//! d.lo[0] = f64::NEG_INFINITY;
//! d.hi[0] = 1.0;
//! assert_eq!(qp.solve(), QpStatus::Solved);
//! assert!((qp.solution()[0] - 0.5).abs() < 1e-12 && (qp.solution()[1] - 0.5).abs() < 1e-12);
//! assert_eq!(qp.iterations(), 1); // one constraint added
//! ```

// Matrix code indexes several arrays with the same subscripts (`H[i][j] x[j]`): index loops
// read as the formulas do.
#![allow(clippy::needless_range_loop)]

use crate::real::{self, Real};

/// Length of the real buffer of a problem with `n` variables and `m` rows.
pub const fn real_len(n: usize, m: usize) -> usize {
    Layout::new(n, m).end
}

/// Length of the index buffer of a problem with `n` variables (the active set and the warm
/// start's, at most `n` constraints each).
pub const fn index_len(n: usize) -> usize {
    2 * n
}

/// The most constraints (`2(n + m)`) a problem may have: their indices are `u16`.
pub const MAX_CONSTRAINTS: usize = u16::MAX as usize;

/// Where each array sits in the real buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Layout {
    h: usize,
    f: usize,
    lb: usize,
    ub: usize,
    a: usize,
    lo: usize,
    hi: usize,
    /// End of the problem data, start of the solver's work space.
    x: usize,
    j: usize,
    r: usize,
    d: usize,
    z: usize,
    rr: usize,
    u: usize,
    /// Cholesky factor `L`, row-major, kept between solves.
    lm: usize,
    /// `1/L_ii`.
    li: usize,
    /// The `H` that `L` factorises.
    hp: usize,
    end: usize,
}

impl Layout {
    const fn new(n: usize, m: usize) -> Self {
        let h = 0;
        let f = h + n * (n + 1) / 2;
        let lb = f + n;
        let ub = lb + n;
        let a = ub + n;
        let lo = a + m * n;
        let hi = lo + m;
        let x = hi + m;
        let j = x + n;
        let r = j + n * n;
        let d = r + n * n;
        let z = d + n;
        let rr = z + n;
        let u = rr + n;
        let lm = u + n;
        let li = lm + n * n;
        let hp = li + n;
        let end = hp + n * (n + 1) / 2;
        Self { h, f, lb, ub, a, lo, hi, x, j, r, d, z, rr, u, lm, li, hp, end }
    }
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum QpStatus {
    /// Not solved yet.
    Unsolved,
    /// The optimum: every constraint holds to [`QpSettings::feasibility_tol`], every
    /// multiplier ≥ 0.
    Solved,
    /// No point satisfies the constraints: a violated constraint that no combination of the
    /// active ones with non-negative multipliers can move (Goldfarb–Idnani's infeasibility
    /// test; the solution buffer holds the last iterate).
    Infeasible,
    /// [`QpSettings::max_iter`] steps taken without reaching the optimum.
    MaxIterations,
    /// `H` is not (numerically) positive definite: a Cholesky pivot ≤ `4n ε H_ii`.
    NotConvex,
    /// The data hold a NaN, an infinite entry of `H`, `f` or `A`, a lower bound of `+∞` or an
    /// upper bound of `−∞`.
    InvalidData,
}

impl QpStatus {
    /// In words, for messages.
    pub fn label(self) -> &'static str {
        match self {
            QpStatus::Unsolved => "unsolved",
            QpStatus::Solved => "solved",
            QpStatus::Infeasible => "infeasible",
            QpStatus::MaxIterations => "max iterations",
            QpStatus::NotConvex => "Hessian not positive definite",
            QpStatus::InvalidData => "invalid data",
        }
    }
}

/// The solver's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSettings<T: Real = f64> {
    /// Most steps (constraint additions and removals) per solve (≥ 1). Default 200.
    pub max_iter: u32,
    /// A constraint counts as violated when its slack is below `−feasibility_tol · (1 + |b|)`
    /// (`b` its bound). Default `0.1 √ε` of the type: 1.5·10⁻⁹ in f64, 3.5·10⁻⁵ in f32.
    pub feasibility_tol: T,
    /// Start from the previous solve's active set (when its multipliers are all ≥ 0 on the new
    /// data). Default on.
    pub warm_start: bool,
}

impl<T: Real> Default for QpSettings<T> {
    fn default() -> Self {
        Self { max_iter: 200, feasibility_tol: T::of(0.1 * libm::sqrt(T::EPSILON)), warm_start: true }
    }
}

/// A buffer of the wrong length for [`DenseQp::new`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QpSizeError {
    /// Which buffer: `"reals"` or `"indices"`, or `"constraints"` when `2(n + m)` exceeds
    /// [`MAX_CONSTRAINTS`].
    pub buffer: &'static str,
    /// Its length.
    pub len: usize,
    /// The length needed.
    pub expected: usize,
}

impl core::fmt::Display for QpSizeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "QP buffer `{}` has length {}, expected {}", self.buffer, self.len, self.expected)
    }
}

/// Residuals of the optimality conditions at a solution ([`DenseQp::kkt`]); all ≥ 0, all 0 at
/// the exact optimum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kkt<T> {
    /// `max_i |(H x + f − Σ_k u_k n_k)_i|` over the active constraints `k`.
    pub stationarity: T,
    /// Largest violation of a bound or row.
    pub primal: T,
    /// Largest negative multiplier, negated (0 if all are ≥ 0).
    pub dual: T,
    /// Largest `|slack|` of an active constraint.
    pub complementarity: T,
}

/// The problem data, to fill before [`DenseQp::solve`] (see the [module docs](self)).
#[derive(Debug)]
pub struct QpData<'a, T> {
    /// Lower triangle of `H`, row by row (`n(n+1)/2`).
    pub h: &'a mut [T],
    /// Linear term `f` (`n`).
    pub f: &'a mut [T],
    /// Lower bounds `lb` (`n`; `−∞` for none).
    pub lb: &'a mut [T],
    /// Upper bounds `ub` (`n`; `+∞` for none).
    pub ub: &'a mut [T],
    /// Rows `A`, row-major (`m × n`).
    pub a: &'a mut [T],
    /// Row lower bounds `lo` (`m`; `−∞` for none).
    pub lo: &'a mut [T],
    /// Row upper bounds `hi` (`m`; `+∞` for none).
    pub hi: &'a mut [T],
}

/// A dense QP of `n` variables and `m` rows with its solver's work space, in the caller's
/// buffers `B` (reals, [`real_len`]) and `I` (`u16` indices, [`index_len`]).
#[derive(Clone, Debug)]
pub struct DenseQp<T: Real, B, I> {
    n: usize,
    m: usize,
    lay: Layout,
    buf: B,
    idx: I,
    /// Active constraints of the last solve.
    q: usize,
    /// Constraints of the warm start (the last solve's active set).
    warm: usize,
    status: QpStatus,
    iterations: u32,
    /// Whether `L` factorises the `H` stored beside it.
    factored: bool,
    /// Whether the last solve reused the factorisation.
    reused: bool,
    /// Settings, read at each solve.
    pub settings: QpSettings<T>,
}

/// Givens rotation `(c, s)` that maps `(a, b)` to `(√(a²+b²), 0)`.
#[inline]
fn givens<T: Real>(a: T, b: T) -> (T, T, T) {
    let h = real::sqrt(a * a + b * b);
    (a / h, b / h, h)
}

/// `(x, y) ← (c x + s y, −s x + c y)` elementwise.
#[inline]
fn rotate<T: Real>(x: &mut [T], y: &mut [T], c: T, s: T) {
    for (xi, yi) in x.iter_mut().zip(y.iter_mut()) {
        let (a, b) = (*xi, *yi);
        *xi = c * a + s * b;
        *yi = c * b - s * a;
    }
}

/// `Σ xᵢ yᵢ` in four interleaved partial sums (independent chains of additions, which the
/// processor overlaps), added at the end: `((s₀ + s₁) + (s₂ + s₃))` + the remainder.
#[inline]
fn dot<T: Real>(x: &[T], y: &[T]) -> T {
    let n = x.len().min(y.len());
    let (x4, xr) = x[..n].split_at(n - n % 4);
    let (y4, yr) = y[..n].split_at(n - n % 4);
    let mut s = [T::zero(); 4];
    for (a, b) in x4.chunks_exact(4).zip(y4.chunks_exact(4)) {
        s[0] += a[0] * b[0];
        s[1] += a[1] * b[1];
        s[2] += a[2] * b[2];
        s[3] += a[3] * b[3];
    }
    let mut t = (s[0] + s[1]) + (s[2] + s[3]);
    for (a, b) in xr.iter().zip(yr) {
        t += *a * *b;
    }
    t
}

/// Two distinct columns `i < j` of a column-major `n × n` matrix, mutably.
#[inline]
fn two_cols<T>(mat: &mut [T], n: usize, i: usize, j: usize) -> (&mut [T], &mut [T]) {
    debug_assert!(i < j);
    let (a, b) = mat.split_at_mut(j * n);
    (&mut a[i * n..(i + 1) * n], &mut b[..n])
}

/// `H = L Lᵀ` (`h` packed lower triangle, `lm` row-major `n × n`, `li` the reciprocals of
/// `L`'s diagonal: one division per row); `false` if a pivot is not above `4n ε H_ii`.
fn cholesky<T: Real>(n: usize, h: &[T], lm: &mut [T], li: &mut [T]) -> bool {
    let rel = T::of(4.0 * n as f64 * T::EPSILON);
    for i in 0..n {
        let hi = &h[i * (i + 1) / 2..i * (i + 1) / 2 + i + 1];
        for j in 0..=i {
            let (ri, rj) = (i * n, j * n);
            let s = hi[j] - dot(&lm[ri..ri + j], &lm[rj..rj + j]);
            if i == j {
                // `s ≤ tol`, or NaN: not positive definite.
                if s.partial_cmp(&(rel * hi[i].abs())) != Some(core::cmp::Ordering::Greater) {
                    return false;
                }
                lm[ri + i] = real::sqrt(s);
                li[i] = T::one() / lm[ri + i];
            } else {
                lm[ri + j] = s * li[j];
            }
        }
    }
    true
}

/// The solver's view of one solve: the data (read) and the work arrays (written).
struct Work<'a, T: Real> {
    n: usize,
    m: usize,
    h: &'a [T],
    f: &'a [T],
    lb: &'a [T],
    ub: &'a [T],
    a: &'a [T],
    lo: &'a [T],
    hi: &'a [T],
    x: &'a mut [T],
    /// `J`, column-major `n × n`.
    jm: &'a mut [T],
    /// `R`, column-major `n × n` (upper triangle of the first `q` columns used).
    rm: &'a mut [T],
    /// `L`, row-major lower triangle.
    lm: &'a [T],
    /// `1/L_ii`.
    li: &'a [T],
    d: &'a mut [T],
    z: &'a mut [T],
    r: &'a mut [T],
    /// Multipliers of the active constraints, in the order of `act`.
    u: &'a mut [T],
    act: &'a mut [u16],
    q: usize,
}

impl<T: Real> Work<'_, T> {
    /// Lower and upper bound of bound-or-row `i`.
    #[inline]
    fn limits(&self, i: usize) -> (T, T) {
        if i < self.n {
            (self.lb[i], self.ub[i])
        } else {
            (self.lo[i - self.n], self.hi[i - self.n])
        }
    }

    /// `a_iᵀ x` of bound-or-row `i` (`x_i` for a bound).
    #[inline]
    fn value(&self, i: usize) -> T {
        if i < self.n {
            self.x[i]
        } else {
            let row = &self.a[(i - self.n) * self.n..(i - self.n + 1) * self.n];
            dot(row, self.x)
        }
    }

    /// Slack `n_kᵀ x − b_k` of constraint `k` (≥ 0 when it holds) and `|b_k|`.
    #[inline]
    fn slack(&self, k: usize) -> (T, T) {
        let (lo, hi) = self.limits(k / 2);
        let v = self.value(k / 2);
        if k.is_multiple_of(2) {
            (v - lo, lo.abs())
        } else {
            (hi - v, hi.abs())
        }
    }

    /// `d ← Jᵀ n_k`.
    fn jt_normal(&mut self, k: usize) {
        let (i, n) = (k / 2, self.n);
        let neg = k % 2 == 1;
        for j in 0..n {
            let col = &self.jm[j * n..(j + 1) * n];
            let v = if i < n { col[i] } else { dot(col, &self.a[(i - n) * n..(i - n + 1) * n]) };
            self.d[j] = if neg { -v } else { v };
        }
    }

    /// `Σ_{j ≥ q} d_j²` and `Σ_j d_j²`.
    fn d_norms(&self) -> (T, T) {
        let tail = dot(&self.d[self.q..self.n], &self.d[self.q..self.n]);
        let head = dot(&self.d[..self.q], &self.d[..self.q]);
        (tail, tail + head)
    }

    /// `r ← R⁻¹ d[..q]` (back substitution).
    fn solve_r(&mut self) {
        let (n, q) = (self.n, self.q);
        for i in (0..q).rev() {
            let mut s = self.d[i];
            for j in i + 1..q {
                s -= self.rm[j * n + i] * self.r[j];
            }
            self.r[i] = s / self.rm[i * n + i];
        }
    }

    /// Adds the constraint whose `Jᵀ n` is in `d` as active number `q`: rotations of `J`'s
    /// columns `q … n−1` zero `d[q+1..]`, and `d[..=q]` becomes column `q` of `R`.
    fn add(&mut self, k: usize, multiplier: T) {
        let (n, q) = (self.n, self.q);
        for j in (q + 1..n).rev() {
            if self.d[j] == T::zero() {
                continue;
            }
            let (c, s, h) = givens(self.d[j - 1], self.d[j]);
            self.d[j - 1] = h;
            self.d[j] = T::zero();
            let (x, y) = two_cols(self.jm, n, j - 1, j);
            rotate(x, y, c, s);
        }
        self.rm[q * n..q * n + q + 1].copy_from_slice(&self.d[..=q]);
        self.act[q] = k as u16;
        self.u[q] = multiplier;
        self.q += 1;
    }

    /// Removes active constraint number `l`: its column of `R` goes, the columns after it move
    /// left, and rotations of rows `j, j+1` of `R` (with `J`'s columns `j, j+1`) make `R`
    /// triangular again.
    fn drop(&mut self, l: usize) {
        let n = self.n;
        let q = self.q;
        for j in l..q - 1 {
            self.rm.copy_within((j + 1) * n..(j + 1) * n + j + 2, j * n);
            self.act[j] = self.act[j + 1];
            self.u[j] = self.u[j + 1];
        }
        self.q -= 1;
        let q = self.q;
        for j in l..q {
            let (a, b) = (self.rm[j * n + j], self.rm[j * n + j + 1]);
            if b == T::zero() {
                continue;
            }
            let (c, s, h) = givens(a, b);
            self.rm[j * n + j] = h;
            self.rm[j * n + j + 1] = T::zero();
            for col in j + 1..q {
                let (x, y) = (self.rm[col * n + j], self.rm[col * n + j + 1]);
                self.rm[col * n + j] = c * x + s * y;
                self.rm[col * n + j + 1] = c * y - s * x;
            }
            let (x, y) = two_cols(self.jm, n, j, j + 1);
            rotate(x, y, c, s);
        }
    }

    /// The minimiser on the active constraints as equalities and its multipliers:
    /// with `w = Jᵀ f` and `y₁ = R⁻ᵀ b_A`, `x = J₁ y₁ − J₂ w₂` and `u = R⁻¹ (y₁ + w₁)`.
    fn equality_point(&mut self) {
        let (n, q) = (self.n, self.q);
        for j in 0..n {
            self.z[j] = dot(&self.jm[j * n..(j + 1) * n], self.f);
        }
        // y₁ (in r): Rᵀ y₁ = b_A, forward substitution.
        for i in 0..q {
            let k = usize::from(self.act[i]);
            let (lo, hi) = self.limits(k / 2);
            let mut s = if k % 2 == 0 { lo } else { -hi };
            for j in 0..i {
                s -= self.rm[i * n + j] * self.r[j];
            }
            self.r[i] = s / self.rm[i * n + i];
        }
        self.x.fill(T::zero());
        for j in 0..n {
            let c = if j < q { self.r[j] } else { -self.z[j] };
            let col = &self.jm[j * n..(j + 1) * n];
            for (xi, cj) in self.x.iter_mut().zip(col) {
                *xi += c * *cj;
            }
        }
        // u = R⁻¹ (y₁ + w₁), via d.
        for i in 0..q {
            self.d[i] = self.r[i] + self.z[i];
        }
        self.solve_r();
        self.u[..q].copy_from_slice(&self.r[..q]);
    }

    /// `J = L⁻ᵀ` (upper triangular): column `c` of `L⁻¹` is row `c` of `J`.
    fn form_j(&mut self) {
        let (n, lm, li) = (self.n, self.lm, self.li);
        self.jm.fill(T::zero());
        for c in 0..n {
            // y = L⁻¹ e_c in d (y_i = 0 for i < c).
            self.d[c] = li[c];
            for i in c + 1..n {
                let row = &lm[i * n..i * n + i];
                let s = dot(&row[c..i], &self.d[c..i]);
                self.d[i] = -s * li[i];
            }
            for i in c..n {
                self.jm[i * n + c] = self.d[i];
            }
        }
    }

    /// `x ← −H⁻¹ f = −L⁻ᵀ L⁻¹ f` (two triangular solves, through `d`).
    fn unconstrained(&mut self) {
        let (n, lm, li) = (self.n, self.lm, self.li);
        for i in 0..n {
            let s = self.f[i] + dot(&lm[i * n..i * n + i], &self.d[..i]);
            self.d[i] = -s * li[i];
        }
        for i in (0..n).rev() {
            let mut s = self.d[i];
            for k in i + 1..n {
                s -= lm[k * n + i] * self.x[k];
            }
            self.x[i] = s * li[i];
        }
    }

    /// Whether every entry is usable (see [`QpStatus::InvalidData`]).
    fn valid(&self) -> bool {
        let finite = |s: &[T]| s.iter().all(|v| v.is_finite());
        // −∞ is a valid lower bound, +∞ a valid upper one; NaN neither.
        let lower_ok = |s: &[T]| s.iter().all(|v| v.is_finite() || *v < T::zero());
        let upper_ok = |s: &[T]| s.iter().all(|v| v.is_finite() || *v > T::zero());
        finite(self.h)
            && finite(self.f)
            && finite(self.a)
            && lower_ok(self.lb)
            && lower_ok(self.lo)
            && upper_ok(self.ub)
            && upper_ok(self.hi)
    }

    /// The most violated inactive constraint and its slack, if any is violated.
    fn most_violated(&self, tol: T) -> Option<(usize, T)> {
        let mut best: Option<(usize, T)> = None;
        for k in 0..2 * (self.n + self.m) {
            let (s, b) = self.slack(k);
            if s < -tol * (T::one() + b) && best.is_none_or(|(_, w)| s < w) && !self.act[..self.q].contains(&(k as u16)) {
                best = Some((k, s));
            }
        }
        best
    }

    /// Goldfarb–Idnani from the current (dual-feasible) point; returns the status and the
    /// steps taken.
    fn iterate(&mut self, settings: &QpSettings<T>) -> (QpStatus, u32) {
        let mut steps = 0u32;
        let tiny = T::of(1e4 * T::EPSILON * T::EPSILON);
        loop {
            let Some((p, mut sp)) = self.most_violated(settings.feasibility_tol) else {
                return (QpStatus::Solved, steps);
            };
            let mut up = T::zero();
            loop {
                if steps >= settings.max_iter {
                    return (QpStatus::MaxIterations, steps);
                }
                steps += 1;
                self.jt_normal(p);
                let (d2, dd) = self.d_norms();
                let n = self.n;
                let q = self.q;
                // z = J₂ d₂: the primal step direction.
                self.z.fill(T::zero());
                for j in q..n {
                    let dj = self.d[j];
                    let col = &self.jm[j * n..(j + 1) * n];
                    for (zi, cj) in self.z.iter_mut().zip(col) {
                        *zi += dj * *cj;
                    }
                }
                self.solve_r();
                // Partial step: the first active multiplier to reach zero.
                let mut t1: Option<(T, usize)> = None;
                for j in 0..q {
                    let rj = self.r[j];
                    if rj > T::zero() {
                        let t = self.u[j] / rj;
                        if t1.is_none_or(|(b, _)| t < b) {
                            t1 = Some((t, j));
                        }
                    }
                }
                // Full step: n_p becomes active (none if n_p depends on the active normals).
                let t2 = if d2 > tiny * dd { Some(-sp / d2) } else { None };
                match (t1, t2) {
                    (None, None) => return (QpStatus::Infeasible, steps),
                    (Some((t, l)), None) => {
                        for j in 0..q {
                            self.u[j] -= t * self.r[j];
                        }
                        up += t;
                        self.drop(l);
                    }
                    (t1, Some(t2)) => {
                        let partial = t1.filter(|(t, _)| *t < t2);
                        let t = partial.map_or(t2, |(t, _)| t);
                        for (xi, zi) in self.x.iter_mut().zip(self.z.iter()) {
                            *xi += t * *zi;
                        }
                        for j in 0..q {
                            self.u[j] -= t * self.r[j];
                        }
                        up += t;
                        match partial {
                            None => {
                                self.add(p, up);
                                break;
                            }
                            Some((_, l)) => {
                                self.drop(l);
                                sp = self.slack(p).0;
                            }
                        }
                    }
                }
            }
        }
    }
}

impl<T: Real, B: AsRef<[T]> + AsMut<[T]>, I: AsRef<[u16]> + AsMut<[u16]>> DenseQp<T, B, I> {
    /// A problem of `n` variables and `m` rows in the buffers `reals` (length at least
    /// [`real_len`]`(n, m)`; what lies beyond is the caller's, [`parts_mut`](Self::parts_mut))
    /// and `indices` (length [`index_len`]`(n)`), with default settings. The data are whatever
    /// the buffers hold: fill them with [`data_mut`](Self::data_mut).
    pub fn new(n: usize, m: usize, reals: B, indices: I) -> Result<Self, QpSizeError> {
        let lay = Layout::new(n, m);
        if 2 * (n + m) > MAX_CONSTRAINTS {
            return Err(QpSizeError { buffer: "constraints", len: 2 * (n + m), expected: MAX_CONSTRAINTS });
        }
        if reals.as_ref().len() < lay.end {
            return Err(QpSizeError { buffer: "reals", len: reals.as_ref().len(), expected: lay.end });
        }
        if indices.as_ref().len() != index_len(n) {
            return Err(QpSizeError { buffer: "indices", len: indices.as_ref().len(), expected: index_len(n) });
        }
        Ok(Self {
            n,
            m,
            lay,
            buf: reals,
            idx: indices,
            q: 0,
            warm: 0,
            status: QpStatus::Unsolved,
            iterations: 0,
            factored: false,
            reused: false,
            settings: QpSettings::default(),
        })
    }

    /// Number of variables `n`.
    pub fn variables(&self) -> usize {
        self.n
    }

    /// Number of rows `m`.
    pub fn rows(&self) -> usize {
        self.m
    }

    /// The problem data, to write.
    pub fn data_mut(&mut self) -> QpData<'_, T> {
        self.parts_mut().0
    }

    /// The problem data and the real buffer's spare tail (beyond [`real_len`]), to write.
    pub fn parts_mut(&mut self) -> (QpData<'_, T>, &mut [T]) {
        let l = self.lay;
        let (data, work) = self.buf.as_mut().split_at_mut(l.x);
        let spare = &mut work[l.end - l.x..];
        let (h, rest) = data.split_at_mut(l.f);
        let (f, rest) = rest.split_at_mut(l.lb - l.f);
        let (lb, rest) = rest.split_at_mut(l.ub - l.lb);
        let (ub, rest) = rest.split_at_mut(l.a - l.ub);
        let (a, rest) = rest.split_at_mut(l.lo - l.a);
        let (lo, hi) = rest.split_at_mut(l.hi - l.lo);
        (QpData { h, f, lb, ub, a, lo, hi }, spare)
    }

    /// The real buffer's spare tail (beyond [`real_len`]).
    pub fn spare(&self) -> &[T] {
        &self.buf.as_ref()[self.lay.end..]
    }

    /// The problem data: `(H packed, f, lb, ub, A, lo, hi)`.
    #[allow(clippy::type_complexity)]
    pub fn data(&self) -> (&[T], &[T], &[T], &[T], &[T], &[T], &[T]) {
        let l = self.lay;
        let b = self.buf.as_ref();
        (&b[l.h..l.f], &b[l.f..l.lb], &b[l.lb..l.ub], &b[l.ub..l.a], &b[l.a..l.lo], &b[l.lo..l.hi], &b[l.hi..l.x])
    }

    /// Solves the problem in the buffers (warm-started if [`QpSettings::warm_start`] and a
    /// previous solve ended [`QpStatus::Solved`]).
    pub fn solve(&mut self) -> QpStatus {
        let (n, m, l) = (self.n, self.m, self.lay);
        let settings = self.settings;
        self.q = 0;
        self.iterations = 0;
        let (data, work) = self.buf.as_mut().split_at_mut(l.x);
        let (x, work) = work.split_at_mut(n);
        let (jm, work) = work.split_at_mut(n * n);
        let (rm, work) = work.split_at_mut(n * n);
        let (d, work) = work.split_at_mut(n);
        let (z, work) = work.split_at_mut(n);
        let (r, work) = work.split_at_mut(n);
        let (u, work) = work.split_at_mut(n);
        let (lm, work) = work.split_at_mut(n * n);
        let (li, work) = work.split_at_mut(n);
        let hp = &mut work[..n * (n + 1) / 2];
        let h = &data[l.h..l.f];
        // The factorisation of the last solve, if H has the same values (a line or a circle).
        self.reused = self.factored && h.iter().zip(hp.iter()).all(|(a, b)| *a == *b);
        let (act, warm) = self.idx.as_mut().split_at_mut(n);
        let mut w = Work {
            n,
            m,
            h,
            f: &data[l.f..l.lb],
            lb: &data[l.lb..l.ub],
            ub: &data[l.ub..l.a],
            a: &data[l.a..l.lo],
            lo: &data[l.lo..l.hi],
            hi: &data[l.hi..l.x],
            x,
            jm,
            rm,
            lm: &[],
            li: &[],
            d,
            z,
            r,
            u,
            act,
            q: 0,
        };
        if !w.valid() {
            self.status = QpStatus::InvalidData;
            return self.status;
        }
        if !self.reused {
            self.factored = false;
            if !cholesky(n, h, lm, li) {
                self.status = QpStatus::NotConvex;
                return self.status;
            }
            hp.copy_from_slice(h);
            self.factored = true;
        }
        w.lm = lm;
        w.li = li;
        let warm_len = if settings.warm_start { self.warm } else { 0 };
        // The unconstrained minimiser; if it is feasible, it is the optimum (H ≻ 0), and J is
        // not needed.
        w.unconstrained();
        if w.most_violated(settings.feasibility_tol).is_none() {
            self.status = QpStatus::Solved;
            self.warm = 0;
            return self.status;
        }
        w.form_j();
        // Warm start: the previous active set, each normal added if independent of those before.
        let tiny = T::of(1e4 * T::EPSILON * T::EPSILON);
        for &k in warm[..warm_len].iter() {
            let k = usize::from(k);
            if k >= 2 * (n + m) {
                continue;
            }
            w.jt_normal(k);
            let (d2, dd) = w.d_norms();
            if d2 > tiny * dd {
                w.add(k, T::zero());
            }
        }
        // The minimiser on the active set; drop the most negative multiplier until all ≥ 0.
        if w.q > 0 {
            loop {
                w.equality_point();
                let worst =
                    (0..w.q).fold(
                        None,
                        |b: Option<(usize, T)>, j| {
                            if w.u[j] < T::zero() && b.is_none_or(|(_, v)| w.u[j] < v) {
                                Some((j, w.u[j]))
                            } else {
                                b
                            }
                        },
                    );
                match worst {
                    Some((j, _)) => w.drop(j),
                    None => break,
                }
            }
        }
        let (status, steps) = w.iterate(&settings);
        let q = w.q;
        self.q = q;
        self.iterations = steps;
        self.status = status;
        if status == QpStatus::Solved {
            warm[..q].copy_from_slice(&w.act[..q]);
            self.warm = q;
        } else {
            self.warm = 0;
        }
        status
    }

    /// Whether the last solve reused the previous solve's factorisation of `H` (every entry
    /// equal).
    pub fn reused_factorisation(&self) -> bool {
        self.reused
    }

    /// Forgets the warm start: the next solve starts from the unconstrained minimiser.
    pub fn forget_warm_start(&mut self) {
        self.warm = 0;
    }

    /// Status of the last solve.
    pub fn status(&self) -> QpStatus {
        self.status
    }

    /// Steps (constraint additions and removals) of the last solve, the warm start's not
    /// counted.
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// The last solve's `x` (its last iterate if it did not end [`QpStatus::Solved`]).
    pub fn solution(&self) -> &[T] {
        &self.buf.as_ref()[self.lay.x..self.lay.j]
    }

    /// Active constraints of the last solve (`k`: side `k mod 2` of bound-or-row `⌊k/2⌋`)
    /// and their multipliers.
    pub fn active(&self) -> impl Iterator<Item = (usize, T)> + '_ {
        let u = &self.buf.as_ref()[self.lay.u..self.lay.end];
        self.idx.as_ref()[..self.q].iter().zip(u).map(|(k, u)| (usize::from(*k), *u))
    }

    /// The lower and upper limit of bound-or-row `i` (`i < n`: the bounds of `x_i`; else row
    /// `i − n`'s `lo`, `hi`): the numbering of the constraints `k` (side `k mod 2` of `⌊k/2⌋`).
    pub fn limits(&self, i: usize) -> (T, T) {
        let (_, _, lb, ub, _, lo, hi) = self.data();
        let n = self.n;
        if i < n {
            (lb[i], ub[i])
        } else {
            (lo[i - n], hi[i - n])
        }
    }

    /// How far the last solution is from the optimality (KKT) conditions, each in the data's
    /// units: an independent check of a solve, computed from the data and the reported active
    /// set and multipliers only.
    pub fn kkt(&self) -> Kkt<T> {
        let (h, f, _, _, a, _, _) = self.data();
        let (n, x) = (self.n, self.solution());
        // g = H x + f − Σ u_k n_k.
        let mut stationarity = T::zero();
        let mut primal = T::zero();
        let value = |i: usize| if i < n { x[i] } else { dot(&a[(i - n) * n..(i - n + 1) * n], x) };
        for i in 0..n + self.m {
            let (l, u) = self.limits(i);
            let v = value(i);
            primal = primal.max(l - v).max(v - u);
        }
        let mut dual = T::zero();
        let mut complementarity = T::zero();
        for (k, u) in self.active() {
            dual = dual.max(-u);
            let (l, h) = self.limits(k / 2);
            let v = value(k / 2);
            complementarity = complementarity.max((if k % 2 == 0 { v - l } else { h - v }).abs());
        }
        for c in 0..n {
            let mut gc = f[c];
            for j in 0..n {
                let (r, col) = if j <= c { (c, j) } else { (j, c) };
                gc += h[r * (r + 1) / 2 + col] * x[j];
            }
            for (k, u) in self.active() {
                let i = k / 2;
                let nc = if i < n {
                    if i == c {
                        T::one()
                    } else {
                        T::zero()
                    }
                } else {
                    a[(i - n) * n + c]
                };
                gc -= if k % 2 == 0 { u * nc } else { -u * nc };
            }
            stationarity = stationarity.max(gc.abs());
        }
        Kkt { stationarity, primal, dual, complementarity }
    }

    /// `½ xᵀ H x + fᵀ x` at the solution.
    pub fn objective(&self) -> T {
        let (h, f, ..) = self.data();
        let x = self.solution();
        let mut s = T::zero();
        for i in 0..self.n {
            let row = &h[i * (i + 1) / 2..i * (i + 1) / 2 + i + 1];
            let mut hx = T::zero();
            for j in 0..i {
                hx += row[j] * x[j];
            }
            s += x[i] * (hx + T::of(0.5) * row[i] * x[i]) + f[i] * x[i];
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use std::vec;
    use std::vec::Vec;

    type Qp = DenseQp<f64, Vec<f64>, Vec<u16>>;

    fn qp(n: usize, m: usize) -> Qp {
        DenseQp::new(n, m, vec![0.0; real_len(n, m)], vec![0; index_len(n)]).unwrap()
    }

    /// A random strictly convex QP: H = MᵀM + δI, bounds around a random point x₀ (so it is
    /// feasible), rows with bounds around A x₀, some sides absent, some tight.
    fn random(rng: &mut SplitMix64, n: usize, m: usize, feasible: bool) -> Qp {
        let mut p = qp(n, m);
        let d = p.data_mut();
        let mm: Vec<f64> = (0..n * n).map(|_| rng.normal()).collect();
        for i in 0..n {
            for j in 0..=i {
                let s: f64 = (0..n).map(|k| mm[k * n + i] * mm[k * n + j]).sum();
                d.h[i * (i + 1) / 2 + j] = s + if i == j { 0.1 } else { 0.0 };
            }
        }
        let x0: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        for i in 0..n {
            d.f[i] = 3.0 * rng.normal();
            let w = rng.uniform_in(0.0, 1.0);
            d.lb[i] = if rng.uniform() < 0.2 { f64::NEG_INFINITY } else { x0[i] - w };
            d.ub[i] = if rng.uniform() < 0.2 { f64::INFINITY } else { x0[i] + w };
        }
        for r in 0..m {
            let mut v = 0.0;
            for c in 0..n {
                let a = if rng.uniform() < 0.5 { rng.normal() } else { 0.0 };
                d.a[r * n + c] = a;
                v += a * x0[c];
            }
            let w = rng.uniform_in(0.0, 0.5);
            d.lo[r] = if rng.uniform() < 0.3 { f64::NEG_INFINITY } else { v - w };
            d.hi[r] = if rng.uniform() < 0.3 { f64::INFINITY } else { v + w };
        }
        if !feasible {
            // A bound below the lower one, or a row whose interval excludes what the bounds allow.
            let i = (rng.next_u64() % n as u64) as usize;
            d.lb[i] = x0[i] + 1.0;
            d.ub[i] = x0[i] + 0.5;
        }
        p
    }

    fn assert_optimal(p: &Qp, what: &str) {
        let k = p.kkt();
        let scale = 1.0 + p.data().1.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(k.stationarity < 1e-8 * scale && k.primal < 1e-8 && k.dual == 0.0 && k.complementarity < 1e-8, "{what}: {k:?}");
    }

    #[test]
    fn random_feasible_problems_meet_the_optimality_conditions() {
        let mut rng = SplitMix64::for_stream(7, 0);
        for case in 0..400 {
            let n = 1 + case % 12;
            let m = case % 9;
            let mut p = random(&mut rng, n, m, true);
            assert_eq!(p.solve(), QpStatus::Solved, "case {case}");
            assert_optimal(&p, &std::format!("case {case}"));
        }
    }

    #[test]
    fn the_warm_start_gives_the_same_optimum_in_fewer_steps() {
        let mut rng = SplitMix64::for_stream(8, 0);
        let (mut cold_steps, mut warm_steps) = (0, 0);
        for case in 0..100 {
            let mut p = random(&mut rng, 10, 6, true);
            assert_eq!(p.solve(), QpStatus::Solved);
            cold_steps += p.iterations();
            let cold: Vec<f64> = p.solution().to_vec();
            // Again on the same data (warm), then on slightly moved data.
            assert_eq!(p.solve(), QpStatus::Solved);
            assert_eq!(p.iterations(), 0, "case {case}: the warm start is the optimum");
            for (a, b) in cold.iter().zip(p.solution()) {
                assert!((a - b).abs() < 1e-9, "case {case}");
            }
            for v in p.data_mut().f.iter_mut() {
                *v += 1e-3;
            }
            assert_eq!(p.solve(), QpStatus::Solved);
            warm_steps += p.iterations();
            assert_optimal(&p, "moved");
        }
        assert!(warm_steps * 4 < cold_steps, "warm {warm_steps} vs cold {cold_steps} steps");
    }

    #[test]
    fn infeasible_problems_are_reported_as_such() {
        let mut rng = SplitMix64::for_stream(9, 0);
        for case in 0..200 {
            let mut p = random(&mut rng, 1 + case % 8, case % 5, false);
            assert_eq!(p.solve(), QpStatus::Infeasible, "case {case}");
        }
        // Rows that contradict each other, with free variables: x₀ + x₁ ≥ 2 and x₀ + x₁ ≤ 1.
        let mut p = qp(2, 2);
        let d = p.data_mut();
        d.h.copy_from_slice(&[1.0, 0.0, 1.0]);
        d.lb.fill(f64::NEG_INFINITY);
        d.ub.fill(f64::INFINITY);
        d.a.copy_from_slice(&[1.0, 1.0, 1.0, 1.0]);
        d.lo.copy_from_slice(&[2.0, f64::NEG_INFINITY]);
        d.hi.copy_from_slice(&[f64::INFINITY, 1.0]);
        assert_eq!(p.solve(), QpStatus::Infeasible);
    }

    #[test]
    fn bad_data_and_limits_have_their_statuses() {
        let mut rng = SplitMix64::for_stream(10, 0);
        let mut p = random(&mut rng, 4, 2, true);
        p.data_mut().h[0] = -1.0;
        assert_eq!(p.solve(), QpStatus::NotConvex);
        let mut p = random(&mut rng, 4, 2, true);
        p.data_mut().f[1] = f64::NAN;
        assert_eq!(p.solve(), QpStatus::InvalidData);
        let mut p = random(&mut rng, 4, 2, true);
        p.data_mut().lb[2] = f64::INFINITY;
        assert_eq!(p.solve(), QpStatus::InvalidData);
        // Bounds that all bind (the unconstrained optimum far outside), at most one step.
        let mut p = qp(3, 0);
        let d = p.data_mut();
        d.h.copy_from_slice(&[1.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
        d.f.fill(-10.0);
        d.lb.fill(-1.0);
        d.ub.fill(1.0);
        p.settings.max_iter = 1;
        assert_eq!(p.solve(), QpStatus::MaxIterations);
        assert_eq!(p.iterations(), 1);
        p.settings.max_iter = 3;
        assert_eq!(p.solve(), QpStatus::Solved);
        assert_eq!(p.solution(), &[1.0, 1.0, 1.0]);
        assert!(DenseQp::<f64, _, _>::new(3, 1, vec![0.0; 5], vec![0u16; 6]).is_err());
    }

    /// f32 on the same problems: the same active sets on well-conditioned data, and the
    /// optimality conditions to f32's precision.
    #[test]
    fn f32_solves_the_same_problems() {
        let mut rng = SplitMix64::for_stream(11, 0);
        for case in 0..100 {
            let p64 = {
                let mut p = random(&mut rng, 6, 4, true);
                p.solve();
                p
            };
            let (n, m) = (6, 4);
            let mut p = DenseQp::<f32, _, _>::new(n, m, vec![0.0f32; real_len(n, m)], vec![0u16; index_len(n)]).unwrap();
            let (h, f, lb, ub, a, lo, hi) = p64.data();
            let d = p.data_mut();
            for (dst, src) in [(d.h, h), (d.f, f), (d.lb, lb), (d.ub, ub), (d.a, a), (d.lo, lo), (d.hi, hi)] {
                for (x, y) in dst.iter_mut().zip(src) {
                    *x = *y as f32;
                }
            }
            assert_eq!(p.solve(), QpStatus::Solved, "case {case}");
            let k = p.kkt();
            assert!(k.primal < 1e-3 && k.complementarity < 1e-3 && k.dual == 0.0, "case {case}: {k:?}");
            let gap = p64.solution().iter().zip(p.solution()).fold(0.0f64, |g, (a, b)| g.max((a - f64::from(*b)).abs()));
            assert!(gap < 1e-2, "case {case}: f32 vs f64 {gap}");
        }
    }
}
