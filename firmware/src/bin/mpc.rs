//! (e) The MPC (`wmr_core::control::mpc::Mpc`: horizon 10, the condensed QP solved by
//! wmr-core's dense active set every tick) behind the PD wheel loops, on the seed's line
//! experiment. See the crate docs of `wmr_firmware` for the loop and its output.
#![no_std]
#![no_main]

use wmr_core::closed_loop::{SeedLine, SeedMpc};
use wmr_firmware::{Loop, Scalar};

#[cortex_m_rt::entry]
fn main() -> ! {
    // In a static (.bss), so that `size` shows the loop's RAM (the controller's buffers with it).
    let Some(l) = cortex_m::singleton!(: Loop<SeedMpc<Scalar>> = SeedLine::closed_loop(SeedLine::mpc())) else { wmr_firmware::fail() };
    wmr_firmware::run("mpc", l)
}
