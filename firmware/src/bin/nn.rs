//! (c) the NN inverse-model controller (`wmr_core::control::nn::NnController<_, 10>`), default
//! gains, untrained start (10 hidden units, `V̂` uniform in ±1 from seed 1), on the seed's line
//! experiment. See the crate docs of `wmr_firmware` for the loop and its output.
#![no_std]
#![no_main]

use wmr_core::closed_loop::SeedLine;
use wmr_core::control::nn::NnController;
use wmr_firmware::{Loop, Scalar};

#[cortex_m_rt::entry]
fn main() -> ! {
    // In a static (.bss), so that `size` shows the loop's RAM (the controller's state with it).
    let Some(l) = cortex_m::singleton!(: Loop<NnController<Scalar, { SeedLine::NN_HIDDEN }>> = SeedLine::closed_loop(SeedLine::nn()))
    else {
        wmr_firmware::fail()
    };
    wmr_firmware::run("nn", l)
}
