//! Between wmr's state and ROS 2's conventions (REP 103: SI units, right-handed frames, x
//! forward, z up; REP 105: `odom` → `base_link`).
//!
//! - **Pose.** wmr's posture `q = (x, y, θ)` is the pose of point A, the midpoint of the
//!   driving-wheel axle (MODEL §1), in the world frame: in ROS, the pose of `base_link` in
//!   `odom`, so `base_link` must sit at the axle midpoint (where ros2_control's
//!   `diff_drive_controller` puts it). θ is the yaw of the orientation quaternion; roll and
//!   pitch are ignored (planar robot).
//! - **Velocity.** wmr's `ν = (v, ω)` is the body velocity of point A: the Odometry twist in
//!   `child_frame_id` (`base_link`), `v = twist.linear.x`, `ω = twist.angular.z`.
//! - **Wheels.** wmr orders wheel quantities `(right, left)`; ROS messages name joints, so the
//!   bridge maps them by name (`--joints LEFT,RIGHT`, ROS's usual order). Wheel speeds and body
//!   velocities convert by MODEL S-2 on the *nominal* geometry (`[model]`).

use crate::msg::{self, Quaternion};
use nalgebra::Vector2;
use wmr_core::kinematics::Pose;

/// Yaw (rad, in `(−π, π]`) of a quaternion, the rotation about z: `atan2(2(wz + xy), 1 − 2(y² + z²))`.
pub fn yaw(q: &Quaternion) -> f64 {
    (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z))
}

/// The quaternion of a rotation by `theta` about z: `(0, 0, sin θ/2, cos θ/2)`.
pub fn quaternion(theta: f64) -> Quaternion {
    let (s, c) = (0.5 * theta).sin_cos();
    Quaternion { x: 0.0, y: 0.0, z: s, w: c }
}

/// wmr's pose from an Odometry message's pose.
pub fn pose_of(o: &msg::Odometry) -> Pose {
    let p = &o.pose.pose;
    Pose::new(p.position.x, p.position.y, yaw(&p.orientation))
}

/// wmr's body velocity `(v m/s, ω rad/s)` from an Odometry message's twist.
pub fn nu_of(o: &msg::Odometry) -> Vector2<f64> {
    Vector2::new(o.twist.twist.linear.x, o.twist.twist.angular.z)
}

/// A `geometry_msgs/Twist` with `linear.x = v` and `angular.z = ω`.
pub fn twist(nu: Vector2<f64>) -> msg::Twist {
    msg::Twist { linear: msg::Vector3 { x: nu[0], ..Default::default() }, angular: msg::Vector3 { z: nu[1], ..Default::default() } }
}

/// The Odometry message of a pose and body velocity at `stamp`.
pub fn odometry(stamp: msg::Time, frame: &str, child: &str, pose: &Pose, nu: Vector2<f64>) -> msg::Odometry {
    msg::Odometry {
        header: msg::Header { stamp, frame_id: frame.into() },
        child_frame_id: child.into(),
        pose: msg::PoseWithCovariance {
            pose: msg::Pose { position: msg::Point { x: pose.x, y: pose.y, z: 0.0 }, orientation: quaternion(pose.theta) },
            covariance: [[0.0; 6]; 6],
        },
        twist: msg::TwistWithCovariance { twist: twist(nu), covariance: [[0.0; 6]; 6] },
    }
}

/// The transform `frame → child` of a pose, for `/tf`.
pub fn transform(stamp: msg::Time, frame: &str, child: &str, pose: &Pose) -> msg::TransformStamped {
    msg::TransformStamped {
        header: msg::Header { stamp, frame_id: frame.into() },
        child_frame_id: child.into(),
        transform: msg::Transform { translation: msg::Vector3 { x: pose.x, y: pose.y, z: 0.0 }, rotation: quaternion(pose.theta) },
    }
}

/// The two wheel joints, by name, in ROS's usual order (left, right).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WheelJoints {
    /// Name of the left wheel's joint.
    pub left: String,
    /// Name of the right wheel's joint.
    pub right: String,
}

impl Default for WheelJoints {
    fn default() -> Self {
        Self { left: "left_wheel_joint".into(), right: "right_wheel_joint".into() }
    }
}

impl WheelJoints {
    /// Parses `LEFT,RIGHT`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.split(',').map(str::trim).collect::<Vec<_>>()[..] {
            [l, r] if !l.is_empty() && !r.is_empty() && l != r => Ok(Self { left: l.into(), right: r.into() }),
            _ => Err(format!("`{s}`: expected two different joint names, LEFT,RIGHT")),
        }
    }

    /// The names in ROS order, `[left, right]`.
    pub fn names(&self) -> [String; 2] {
        [self.left.clone(), self.right.clone()]
    }

    /// `(right, left)` of a JointState array (`velocity` or `effort`), by joint name: `None`
    /// when a joint is missing or the array is shorter than the names.
    pub fn pick(&self, j: &msg::JointState, values: &[f64]) -> Option<Vector2<f64>> {
        let at = |n: &str| j.name.iter().position(|x| x == n).and_then(|i| values.get(i).copied());
        Some(Vector2::new(at(&self.right)?, at(&self.left)?))
    }

    /// A JointState of `(right, left)` positions, velocities and efforts, in ROS order.
    pub fn joint_state(&self, stamp: msg::Time, position: Vector2<f64>, velocity: Vector2<f64>, effort: Vector2<f64>) -> msg::JointState {
        msg::JointState {
            header: msg::Header { stamp, frame_id: String::new() },
            name: self.names().to_vec(),
            position: vec![position[1], position[0]],
            velocity: vec![velocity[1], velocity[0]],
            effort: vec![effort[1], effort[0]],
        }
    }

    /// The efforts command of `(right, left)` torques, in ROS order (`[left, right]`), with an
    /// empty layout as ros2_control's forward-command controllers expect.
    pub fn efforts(&self, tau: Vector2<f64>) -> msg::Float64MultiArray {
        msg::Float64MultiArray { layout: Default::default(), data: vec![tau[1], tau[0]] }
    }

    /// `(right, left)` of an efforts command in ROS order; `None` unless it has two values.
    pub fn from_efforts(&self, m: &msg::Float64MultiArray) -> Option<Vector2<f64>> {
        let off = m.layout.data_offset as usize;
        match m.data.get(off..) {
            Some([l, r]) => Some(Vector2::new(*r, *l)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_round_trips_over_the_circle() {
        for k in -20..=20 {
            let th = k as f64 * 0.157;
            let back = yaw(&quaternion(th));
            assert!((wmr_core::angle::wrap_angle(back - th)).abs() < 1e-12, "{th} -> {back}");
        }
        // A quaternion with roll and pitch: yaw is the z rotation of the ZYX decomposition.
        let (r, p, y) = (0.1f64, -0.2f64, 0.7f64);
        let (cr, sr, cp, sp, cy, sy) =
            ((r / 2.0).cos(), (r / 2.0).sin(), (p / 2.0).cos(), (p / 2.0).sin(), (y / 2.0).cos(), (y / 2.0).sin());
        let q = Quaternion {
            w: cr * cp * cy + sr * sp * sy,
            x: sr * cp * cy - cr * sp * sy,
            y: cr * sp * cy + sr * cp * sy,
            z: cr * cp * sy - sr * sp * cy,
        };
        assert!((yaw(&q) - y).abs() < 1e-12);
    }

    #[test]
    fn joints_map_by_name_not_position() {
        let j = WheelJoints::default();
        let msg = msg::JointState {
            name: vec!["right_wheel_joint".into(), "left_wheel_joint".into(), "caster".into()],
            velocity: vec![1.0, 2.0, 3.0],
            ..Default::default()
        };
        assert_eq!(j.pick(&msg, &msg.velocity), Some(Vector2::new(1.0, 2.0)));
        assert_eq!(j.pick(&msg, &[1.0]), None);
        let e = j.efforts(Vector2::new(0.5, -0.25));
        assert_eq!(e.data, vec![-0.25, 0.5]);
        assert_eq!(j.from_efforts(&e), Some(Vector2::new(0.5, -0.25)));
        assert!(WheelJoints::parse("a,a").is_err() && WheelJoints::parse("a").is_err());
        assert_eq!(WheelJoints::parse(" l , r ").unwrap(), WheelJoints { left: "l".into(), right: "r".into() });
    }
}
