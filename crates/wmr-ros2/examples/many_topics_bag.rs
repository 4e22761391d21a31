//! Writes a rosbag2 MCAP file with many topics wmr does not read, to time the bag reader
//! (docs/ros2.md §8): `cargo run --release -p wmr-ros2 --no-default-features --example
//! many_topics_bag -- OUT.mcap [TOPICS] [TICKS]` (default 60 000 other topics, each with its own
//! schema and one message, then 2000 ticks of 1 ms on /odom, /joint_states and
//! /effort_controller/commands); then `wmr identify --bag OUT.mcap`.

use wmr_ros2::bag::{self, BagTopics, WriteOptions};
use wmr_sim::log::LogRow;

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let out = args.next().ok_or("usage: many_topics_bag OUT.mcap [TOPICS] [TICKS]")?;
    let number = |a: Option<String>, default: usize| a.map_or(Ok(default), |s| s.parse::<usize>().map_err(|e| format!("`{s}`: {e}")));
    let other_topics = number(args.next(), 60_000)?;
    let ticks = number(args.next(), 2000)?;
    // An excitation that identifies every parameter: both wheels' torques vary, the robot turns.
    let rows: Vec<LogRow> = (0..ticks)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let (s, c) = (7.0 * t).sin_cos();
            LogRow { t, nu: [0.5 + 0.2 * s, 0.8 * c], torque: [0.6 + 0.4 * s, 0.5 - 0.3 * c], ..LogRow::default() }
        })
        .collect();
    let options = WriteOptions { other_topics, ..WriteOptions::default() };
    let geometry = wmr_core::params::RobotParams::default();
    bag::write_rows_with(std::path::Path::new(&out), &rows, &BagTopics::default(), &geometry, &options)?;
    println!("wrote {out}: {other_topics} other topics, {ticks} ticks");
    Ok(())
}
