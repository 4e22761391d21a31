//! `--bag`: rosbag2 MCAP files as logged runs for `wmr train` and `wmr identify`
//! (`wmr_ros2::bag`, docs/ros2.md). Read only when wmr-cli is built with the feature `ros2`;
//! without it the options exist and say how to get it.

use crate::CliError;
use std::path::{Path, PathBuf};
use wmr_core::params::RobotParams;
use wmr_sim::log::LogRow;

/// The bag options `wmr train` and `wmr identify` share.
#[derive(clap::Args, Debug, Clone)]
pub struct BagArgs {
    /// rosbag2 files in MCAP format (docs/ros2.md): each is one logged run, read under the CSV
    /// logs' rules. Needs wmr built with `--features ros2`.
    #[arg(long, num_args = 1..)]
    pub bag: Vec<PathBuf>,
    /// The bags' odometry topic (nav_msgs/msg/Odometry).
    #[arg(long, default_value = "/odom")]
    pub bag_odom_topic: String,
    /// The bags' joint states topic (sensor_msgs/msg/JointState).
    #[arg(long, default_value = "/joint_states")]
    pub bag_joint_states_topic: String,
    /// The bags' effort command topic (std_msgs/msg/Float64MultiArray, [left, right]).
    #[arg(long, default_value = "/effort_controller/commands")]
    pub bag_effort_topic: String,
    /// The wheel joints, LEFT,RIGHT.
    #[arg(long, default_value = "left_wheel_joint,right_wheel_joint")]
    pub bag_joints: String,
    /// Each tick's body velocity: the odometry twist, or the joint states' wheel speeds (through
    /// --robot's [model] geometry).
    #[arg(long, default_value = "odom", value_parser = ["odom", "joints"])]
    pub bag_velocity: String,
    /// Each tick's torques: the effort command that answered it, or the joint states' efforts.
    #[arg(long, default_value = "effort", value_parser = ["effort", "joint-states"])]
    pub bag_torque: String,
}

impl BagArgs {
    /// The rows of one bag (every tick: t, v, ω, τ_R, τ_L).
    #[cfg(feature = "ros2")]
    pub fn read(&self, path: &Path, geometry: &RobotParams) -> Result<Vec<LogRow>, CliError> {
        use wmr_ros2::bag::{self, BagTopics, TorqueSource, VelocitySource};
        let joints = wmr_ros2::convert::WheelJoints::parse(&self.bag_joints).map_err(|e| format!("--bag-joints {e}"))?;
        let topics = BagTopics {
            odom: self.bag_odom_topic.clone(),
            joint_states: self.bag_joint_states_topic.clone(),
            effort: self.bag_effort_topic.clone(),
            joints,
            velocity: if self.bag_velocity == "joints" { VelocitySource::JointStates } else { VelocitySource::Odometry },
            torque: if self.bag_torque == "joint-states" { TorqueSource::JointStates } else { TorqueSource::EffortTopic },
        };
        Ok(bag::read_training_rows(path, &topics, geometry)?)
    }

    /// Without the feature: an error that says how to build with it.
    #[cfg(not(feature = "ros2"))]
    pub fn read(&self, path: &Path, _geometry: &RobotParams) -> Result<Vec<LogRow>, CliError> {
        Err(format!(
            "--bag {}: this wmr was built without ROS 2 bag support; build it with `cargo build --release -p wmr-cli --features ros2`",
            path.display()
        )
        .into())
    }
}
