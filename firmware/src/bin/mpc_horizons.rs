//! The MPC's cost per tick against its horizon on a time-varying reference (the built-in
//! `figure_eight`: Γ and P rebuilt and refactorised every tick), [`TICKS`] ticks from the
//! scenario's start, in two settings: the `mpc` kind's default bounds (`bounds=default`:
//! none active on this transient) and tight speed, yaw-rate and acceleration bounds
//! (`bounds=tight`: `v_max = 0.6`, `omega_max = 0.8`, `a_max = 2`, active while the robot catches
//! up, so the active set works every tick). N = 5 … 30 in f32; 5 and 10 in f64 (software
//! floating point, 10× slower). One line per horizon and setting:
//!
//! ```text
//! wmr-firmware sweep controller=mpc scalar=<f32|f64> bounds=<default|tight> horizon=<N>
//!   ticks=<> step_insns_mean=<> step_insns_max=<> e_pos_rms_m=<> reals=<buffer length>
//! ```
//!
//! The buffers of the largest horizon are one static array; each horizon's MPC borrows its
//! share (`Mpc<T, &mut [T], &mut [u16]>`).
#![no_std]
#![no_main]

use cortex_m_semihosting::{debug, hprintln};
use wmr_core::closed_loop::{ClosedLoop, SeedLine};
use wmr_core::control::mpc::{self, Mpc, MpcConfig};
use wmr_core::control::pd::{PdGains, WithWheelPd};
use wmr_core::kinematics::Pose;
use wmr_core::nalgebra::Vector2;
use wmr_core::real::Real;
use wmr_core::reference::FigureEight;
use wmr_firmware::Scalar;

/// Horizons swept.
#[cfg(not(feature = "f64"))]
const HORIZONS: &[usize] = &[5, 10, 15, 20, 25, 30];
/// Horizons swept.
#[cfg(feature = "f64")]
const HORIZONS: &[usize] = &[5, 10];
/// Ticks per horizon (0.5 s: the transient, bounds active).
const TICKS: u32 = 500;
/// Buffer lengths of the largest horizon with one rate bound.
const REALS: usize = mpc::real_len(30, 1);
const INDICES: usize = mpc::index_len(30);

#[cortex_m_rt::entry]
fn main() -> ! {
    let Some(reals) = cortex_m::singleton!(: [Scalar; REALS] = [0.0; REALS]) else { wmr_firmware::fail() };
    let Some(indices) = cortex_m::singleton!(: [u16; INDICES] = [0; INDICES]) else { wmr_firmware::fail() };
    wmr_firmware::start();
    let of = Scalar::of;
    for (bounds, n) in ["default", "tight"].into_iter().flat_map(|b| HORIZONS.iter().map(move |&n| (b, n))) {
        let cfg = if bounds == "tight" {
            MpcConfig { horizon: n, v_max: of(0.6), omega_max: of(0.8), a_max: Some(of(2.0)), ..MpcConfig::default() }
        } else {
            MpcConfig { horizon: n, ..MpcConfig::default() }
        };
        let (r_len, i_len) = (Mpc::<Scalar, &mut [Scalar], &mut [u16]>::real_len(&cfg), mpc::index_len(n));
        let Ok(m) = Mpc::new(cfg, of(SeedLine::CONTROL_PERIOD), &mut reals[..r_len], &mut indices[..i_len]) else { wmr_firmware::fail() };
        let controller = WithWheelPd::new(m, PdGains::default(), SeedLine::robot());
        let eight = FigureEight { centre: [of(0.0); 2], amplitude: of(2.0), frequency: of(0.2) };
        let start = Pose::new(of(-0.3), of(-0.3), of(0.0));
        let mut l = ClosedLoop::new(SeedLine::robot(), eight, controller, start, Vector2::zeros(), of(SeedLine::CONTROL_PERIOD), 1);
        let t = wmr_firmware::timed_ticks("mpc", &mut l, TICKS);
        hprintln!(
            "wmr-firmware sweep controller=mpc scalar={} bounds={} horizon={} ticks={} step_insns_mean={:.1} step_insns_max={} e_pos_rms_m={:e} reals={}",
            Scalar::NAME,
            bounds,
            n,
            TICKS,
            t.mean_insns,
            t.max_insns,
            l.rms_position_error(),
            r_len
        );
    }
    debug::exit(debug::EXIT_SUCCESS);
    #[allow(clippy::empty_loop)]
    loop {}
}
