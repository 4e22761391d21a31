//! wmr on ROS 2: the tracking controllers of wmr as a ROS 2 node, wmr's simulated robot as a
//! node beside it, and rosbag2 (MCAP) logs of a real robot as input to training and
//! identification. Pure Rust (ros2-client on RustDDS): no ROS installation is needed to build,
//! test or run it. The user's guide is `docs/ros2.md`.
//!
//! - [`msg`]: the ROS 2 messages (serde structs) and their CDR encoding;
//! - [`convert`]: wmr's state and commands in ROS's conventions (frames, units, joint order);
//! - [`track`]: the controller node's logic without DDS (time origin, levels, limits);
//! - [`bag`]: rosbag2 MCAP files as log rows for `wmr train --bag` and `wmr identify --bag`;
//! - `node` (feature `dds`, default): the `track` and `sim` nodes over DDS.
//!
//! The binary `wmr-ros2` runs the nodes: `wmr-ros2 track SCENARIO --controller NAME` and
//! `wmr-ros2 sim SCENARIO`.

#![warn(missing_docs)]

pub mod bag;
pub mod convert;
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
