//! (d) NN gain tuning (`wmr_core::control::gain_tuning::NnGainTuning`): computed torque whose
//! gains adapt online through an NN direct model, the kind's defaults (8 hidden units, `V̂`
//! uniform in ±1 from seed 7, `Ŵ = 0`), on the seed's line experiment. See the crate docs of
//! `wmr_firmware` for the loop and its output.
#![no_std]
#![no_main]

use wmr_core::closed_loop::SeedLine;
use wmr_core::control::gain_tuning::NnGainTuning;
use wmr_firmware::{Loop, Scalar};

#[cortex_m_rt::entry]
fn main() -> ! {
    // In a static (.bss), so that `size` shows the loop's RAM (the controller's state with it).
    let Some(l) = cortex_m::singleton!(: Loop<NnGainTuning<Scalar>> = SeedLine::closed_loop(SeedLine::nn_gain_tuning())) else {
        wmr_firmware::fail()
    };
    wmr_firmware::run("gt", l)
}
