//! (a) Kanayama's kinematic law + PD wheel loops (`wmr_core::control::pd::KinematicPd`), default gains, on the seed's line experiment. See the crate docs of `wmr_firmware` for the loop and
//! its output.
#![no_std]
#![no_main]

use wmr_core::closed_loop::SeedLine;
use wmr_core::control::pd::KinematicPd;
use wmr_firmware::{Loop, Scalar};

#[cortex_m_rt::entry]
fn main() -> ! {
    // In a static (.bss), so that `size` shows the loop's RAM (the controller's state with it).
    let Some(l) = cortex_m::singleton!(: Loop<KinematicPd<Scalar>> = SeedLine::closed_loop(SeedLine::pd())) else { wmr_firmware::fail() };
    wmr_firmware::run("pd", l)
}
