//! wmr on ROS 2: the tracking controllers of wmr as a ROS 2 node, wmr's simulated robot as a
//! node beside it, and rosbag2 (MCAP) logs of a real robot as input to training and
//! identification. Pure Rust (ros2-client on RustDDS): no ROS installation is needed to build,
//! test or run it. The user's guide is `docs/ros2.md`.
//!
//! - [`msg`]: the ROS 2 messages (serde structs) and their CDR encoding;
//! - [`convert`]: wmr's state and commands in ROS's conventions (frames, units, joint order);
//! - [`track`]: the controller node's logic without DDS (time origin, levels, limits);
//! - [`guard`]: what the controller node lets through (plausible stamps, poses, clocks) and
//!   warnings that do not flood;
//! - [`bag`]: rosbag2 MCAP files as log rows for `wmr train --bag` and `wmr identify --bag`;
//! - `node` (feature `dds`, default): the `track` and `sim` nodes over DDS.
//!
//! The binary `wmr-ros2` runs the nodes: `wmr-ros2 track SCENARIO --controller NAME` and
//! `wmr-ros2 sim SCENARIO`.

#![warn(missing_docs)]

pub mod bag;
pub mod convert;
pub mod guard;
pub mod msg;
#[cfg(feature = "dds")]
pub mod node;
pub mod track;

use wmr_sim::scenario::{ControllerSpec, LoadedScenario};

/// The scenario's controller entry named `name`, or its only entry when `name` is `None`.
pub fn select_controller(s: &LoadedScenario, name: Option<&str>) -> Result<ControllerSpec, String> {
    let all = s.controllers();
    let names: Vec<&str> = all.iter().map(ControllerSpec::name).collect();
    match name {
        Some(n) => all
            .iter()
            .find(|c| c.name() == n)
            .cloned()
            .ok_or_else(|| format!("{}: no controller entry named `{n}` (the scenario has: {})", s.origin, names.join(", "))),
        None if all.len() == 1 => Ok(all[0].clone()),
        None => Err(format!("{}: {} controller entries ({}): choose one with --controller NAME", s.origin, all.len(), names.join(", "))),
    }
}

/// A number for a message: up to 6 significant digits, in exponent form outside 10⁻³ … 10⁹
/// (`1e-30`, `1e300`, `0.15`, `20`), so that neither computed values (`0.15000000000000002`)
/// nor huge or tiny ones (300 digits) are printed in full.
pub fn num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e9).contains(&a) {
        let s = format!("{x:.5e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
        return format!("{m}e{e}");
    }
    let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn numbers_print_briefly() {
        let cases = [
            (0.15000000000000002, "0.15"),
            (20.0, "20"),
            (1e-30, "1e-30"),
            (1e300, "1e300"),
            (-2.5e-7, "-2.5e-7"),
            (0.001, "0.001"),
            (123456.7, "123457"),
            (3.0 / 0.15, "20"),
            (0.0, "0"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ];
        for (x, s) in cases {
            assert_eq!(super::num(x), s, "{x}");
        }
    }
}
