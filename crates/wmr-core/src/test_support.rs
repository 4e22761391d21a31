//! Shared by the unit tests that run a controller's f32 instance against its f64 instance
//! (one per controller module): the closed loop's reference, the run that records their rows,
//! and the deviation they bound.

use crate::closed_loop::ClosedLoop;
use crate::control::{Command, ControlInput, Controller, MAX_SIGNALS};
use crate::kinematics::Pose;
use crate::params::RobotParams;
use crate::real::Real;
use crate::reference::Circle;
use nalgebra::Vector2;

/// The circle the closed-loop comparisons track: radius 2 m about the origin at 0.5 m/s,
/// counter-clockwise from the bottom (θ_r(0) = 0).
pub(crate) fn circle<T: Real>() -> Circle<T> {
    Circle {
        centre: [T::zero(); 2],
        radius: T::of(2.0),
        speed: T::of(0.5),
        start_angle: T::of(-core::f64::consts::FRAC_PI_2),
        clockwise: false,
    }
}

/// Runs a torque-commanding `controller` on the [`circle`] against the true robot `truth`,
/// from `pose` and `nu`, for 3 s at 1 kHz ([`ClosedLoop`]: ideal actuators, one RK4 step a
/// tick): one row per tick of the state (5), the torque command (2) and the first `N − 7` of the
/// controller's signals. `each(input, controller, signals)` sees every tick's input, the
/// controller after its step and all its signals, for a test's own checks.
pub(crate) fn circle_rows<T: Real, C: Controller<T>, const N: usize>(
    truth: RobotParams<T>,
    controller: C,
    pose: Pose<T>,
    nu: Vector2<T>,
    mut each: impl FnMut(&ControlInput<T>, &C, &[T]),
) -> std::vec::Vec<[f64; N]> {
    let mut l = ClosedLoop::new(truth, circle(), controller, pose, nu, T::of(1e-3), 1);
    let n = l.controller.signals().len();
    let mut rows = std::vec::Vec::new();
    for _ in 0..3000 {
        let input = l.input();
        let tau = l.controller.step(&input).value();
        let mut sig = [T::zero(); MAX_SIGNALS];
        l.controller.read_signals(&mut sig[..n]);
        each(&input, &l.controller, &sig[..n]);
        rows.push(row(l.state().into_iter().chain(tau.iter().copied()).chain(sig[..N - 7].iter().copied())));
        l.advance(Command::Torque(tau)).unwrap();
    }
    rows
}

/// Largest deviation of `b` from `a` over all rows in the columns `cols`, each column
/// relative to its scale `1 + max |a|` over the run; and the column where it occurs. A NaN
/// deviation counts as the worst.
pub(crate) fn worst_deviation<const N: usize>(a: &[[f64; N]], b: &[[f64; N]], cols: core::ops::Range<usize>) -> (f64, usize) {
    assert_eq!(a.len(), b.len());
    let mut worst = (0.0_f64, cols.start);
    for j in cols {
        let scale = 1.0 + a.iter().fold(0.0_f64, |m, r| m.max(r[j].abs()));
        for (ra, rb) in a.iter().zip(b) {
            let d = (ra[j] - rb[j]).abs() / scale;
            if d > worst.0 || d.is_nan() {
                worst = (d, j);
            }
        }
    }
    worst
}

/// The values as f64, in order (exactly `N` of them).
pub(crate) fn row<const N: usize, T: Real>(xs: impl IntoIterator<Item = T>) -> [f64; N] {
    let mut r = [f64::NAN; N];
    let mut n = 0;
    for x in xs {
        r[n] = x.to_f64();
        n += 1;
    }
    assert_eq!(n, N);
    r
}
