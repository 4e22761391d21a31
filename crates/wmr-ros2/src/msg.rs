//! The ROS 2 messages the bridge speaks, as plain serde structs, and their CDR encoding.
//!
//! Each struct has the fields of its `.msg` definition, in order, with the IDL types of
//! `rosidl` (ROS 2 Jazzy; the definitions have not changed since Foxy): `float64` is `f64`,
//! `string` is `String`, `T[]` is `Vec<T>`, and the fixed `float64[36]` covariances are
//! `[[f64; 6]; 6]` (serde has no arrays longer than 32; CDR lays both out as 36 doubles, with no
//! length). [`TYPE`](RosMessage::TYPE) gives the ROS type name; the DDS type name that a
//! non-ROS DDS peer must use is [`RosMessage::dds_type_name`] (`nav_msgs::msg::dds_::Odometry_`).
//!
//! On the wire and in rosbag2 files a message is CDR (XCDR1, little endian) after a 4-byte
//! encapsulation header `00 01 00 00` ([`encode`], [`decode`]); a unit test checks the bytes
//! of an `Odometry` against the layout of the CDR specification (OMG DDS-XTypes 1.3, §7.4.3).

use serde::{de::DeserializeOwned, Deserialize, Serialize};

/// A ROS 2 message type: its package and name (`nav_msgs`, `Odometry`).
pub trait RosMessage: Serialize + DeserializeOwned {
    /// `(package, name)`: the ROS type is `package/msg/name`.
    const TYPE: (&'static str, &'static str);

    /// The ROS type name, `nav_msgs/msg/Odometry`.
    fn ros_type_name() -> String {
        format!("{}/msg/{}", Self::TYPE.0, Self::TYPE.1)
    }

    /// The DDS type name of ROS 2's rmw layers, `nav_msgs::msg::dds_::Odometry_`: what a plain
    /// DDS participant (Cyclone, Fast DDS) must register to talk to ROS 2 nodes.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::TYPE.0, Self::TYPE.1)
    }

    /// The ROS 2 type hash of the type ([`type_hash`]): `RIHS01_` and 64 hex digits.
    fn type_hash() -> String {
        type_hash(&Self::ros_type_name()).unwrap_or_else(|| unreachable!("every RosMessage has a type description"))
    }
}

/// A field of a type description (REP 2011; `type_description_interfaces/msg/Field`): its name,
/// its `FieldType` id, its array capacity and the nested type's name.
struct Field(&'static str, u8, u32, &'static str);

// `type_description_interfaces/msg/FieldType` ids.
const NESTED: u8 = 1;
const UINT8: u8 = 3;
const INT32: u8 = 6;
const UINT32: u8 = 7;
const DOUBLE: u8 = 11;
const BYTE: u8 = 16;
const STRING: u8 = 17;
/// Added to a type's id for a fixed array (`T[N]`).
const ARRAY: u8 = 48;
/// Added to a type's id for an unbounded sequence (`T[]`).
const SEQUENCE: u8 = 144;

/// The fields of every message the bridge speaks and of the types they contain, as rosidl
/// describes them (Jazzy's `.msg` files; constants are not fields, and `std_msgs/Empty` has
/// rosidl's placeholder).
const DESCRIPTIONS: &[(&str, &[Field])] = &[
    ("builtin_interfaces/msg/Time", &[Field("sec", INT32, 0, ""), Field("nanosec", UINT32, 0, "")]),
    ("std_msgs/msg/Header", &[Field("stamp", NESTED, 0, "builtin_interfaces/msg/Time"), Field("frame_id", STRING, 0, "")]),
    ("geometry_msgs/msg/Point", &[Field("x", DOUBLE, 0, ""), Field("y", DOUBLE, 0, ""), Field("z", DOUBLE, 0, "")]),
    ("geometry_msgs/msg/Vector3", &[Field("x", DOUBLE, 0, ""), Field("y", DOUBLE, 0, ""), Field("z", DOUBLE, 0, "")]),
    (
        "geometry_msgs/msg/Quaternion",
        &[Field("x", DOUBLE, 0, ""), Field("y", DOUBLE, 0, ""), Field("z", DOUBLE, 0, ""), Field("w", DOUBLE, 0, "")],
    ),
    (
        "geometry_msgs/msg/Pose",
        &[Field("position", NESTED, 0, "geometry_msgs/msg/Point"), Field("orientation", NESTED, 0, "geometry_msgs/msg/Quaternion")],
    ),
    (
        "geometry_msgs/msg/PoseWithCovariance",
        &[Field("pose", NESTED, 0, "geometry_msgs/msg/Pose"), Field("covariance", DOUBLE + ARRAY, 36, "")],
    ),
    (
        "geometry_msgs/msg/Twist",
        &[Field("linear", NESTED, 0, "geometry_msgs/msg/Vector3"), Field("angular", NESTED, 0, "geometry_msgs/msg/Vector3")],
    ),
    (
        "geometry_msgs/msg/TwistWithCovariance",
        &[Field("twist", NESTED, 0, "geometry_msgs/msg/Twist"), Field("covariance", DOUBLE + ARRAY, 36, "")],
    ),
    (
        "geometry_msgs/msg/TwistStamped",
        &[Field("header", NESTED, 0, "std_msgs/msg/Header"), Field("twist", NESTED, 0, "geometry_msgs/msg/Twist")],
    ),
    (
        "nav_msgs/msg/Odometry",
        &[
            Field("header", NESTED, 0, "std_msgs/msg/Header"),
            Field("child_frame_id", STRING, 0, ""),
            Field("pose", NESTED, 0, "geometry_msgs/msg/PoseWithCovariance"),
            Field("twist", NESTED, 0, "geometry_msgs/msg/TwistWithCovariance"),
        ],
    ),
    (
        "sensor_msgs/msg/JointState",
        &[
            Field("header", NESTED, 0, "std_msgs/msg/Header"),
            Field("name", STRING + SEQUENCE, 0, ""),
            Field("position", DOUBLE + SEQUENCE, 0, ""),
            Field("velocity", DOUBLE + SEQUENCE, 0, ""),
            Field("effort", DOUBLE + SEQUENCE, 0, ""),
        ],
    ),
    ("std_msgs/msg/MultiArrayDimension", &[Field("label", STRING, 0, ""), Field("size", UINT32, 0, ""), Field("stride", UINT32, 0, "")]),
    (
        "std_msgs/msg/MultiArrayLayout",
        &[Field("dim", NESTED + SEQUENCE, 0, "std_msgs/msg/MultiArrayDimension"), Field("data_offset", UINT32, 0, "")],
    ),
    (
        "std_msgs/msg/Float64MultiArray",
        &[Field("layout", NESTED, 0, "std_msgs/msg/MultiArrayLayout"), Field("data", DOUBLE + SEQUENCE, 0, "")],
    ),
    (
        "geometry_msgs/msg/Transform",
        &[Field("translation", NESTED, 0, "geometry_msgs/msg/Vector3"), Field("rotation", NESTED, 0, "geometry_msgs/msg/Quaternion")],
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        &[
            Field("header", NESTED, 0, "std_msgs/msg/Header"),
            Field("child_frame_id", STRING, 0, ""),
            Field("transform", NESTED, 0, "geometry_msgs/msg/Transform"),
        ],
    ),
    ("tf2_msgs/msg/TFMessage", &[Field("transforms", NESTED + SEQUENCE, 0, "geometry_msgs/msg/TransformStamped")]),
    ("rosgraph_msgs/msg/Clock", &[Field("clock", NESTED, 0, "builtin_interfaces/msg/Time")]),
    ("std_msgs/msg/Empty", &[Field("structure_needs_at_least_one_member", UINT8, 0, "")]),
    ("diagnostic_msgs/msg/KeyValue", &[Field("key", STRING, 0, ""), Field("value", STRING, 0, "")]),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        &[
            Field("level", BYTE, 0, ""),
            Field("name", STRING, 0, ""),
            Field("message", STRING, 0, ""),
            Field("hardware_id", STRING, 0, ""),
            Field("values", NESTED + SEQUENCE, 0, "diagnostic_msgs/msg/KeyValue"),
        ],
    ),
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        &[Field("header", NESTED, 0, "std_msgs/msg/Header"), Field("status", NESTED + SEQUENCE, 0, "diagnostic_msgs/msg/DiagnosticStatus")],
    ),
];

fn fields_of(type_name: &str) -> Option<&'static [Field]> {
    DESCRIPTIONS.iter().find(|(n, _)| *n == type_name).map(|(_, f)| *f)
}

/// The JSON of one type's description, as rosidl writes it for hashing (no default values;
/// Python's `json.dumps` with separators `", "` and `": "`).
fn individual_json(type_name: &str, fields: &[Field]) -> String {
    let fields: Vec<String> = fields
        .iter()
        .map(|Field(name, id, capacity, nested)| {
            format!(
                "{{\"name\": \"{name}\", \"type\": {{\"type_id\": {id}, \"capacity\": {capacity}, \"string_capacity\": 0, \"nested_type_name\": \"{nested}\"}}}}"
            )
        })
        .collect();
    format!("{{\"type_name\": \"{type_name}\", \"fields\": [{}]}}", fields.join(", "))
}

/// The ROS 2 type hash of `type_name` (`nav_msgs/msg/Odometry`), REP 2011's RIHS01: `RIHS01_`
/// and the hex SHA-256 of the type description's canonical JSON — the type's fields, then every
/// type it refers to, directly or not, sorted by name — as `rosidl_generator_type_description`
/// computes it and rmw layers announce it (`typehash=…;` in an endpoint's USER_DATA). `None` for
/// a type the bridge does not know.
pub fn type_hash(type_name: &str) -> Option<String> {
    use sha2::Digest;
    let fields = fields_of(type_name)?;
    let mut referenced = std::collections::BTreeSet::new();
    let mut queue: Vec<&str> = fields.iter().map(|f| f.3).filter(|n| !n.is_empty()).collect();
    while let Some(t) = queue.pop() {
        if referenced.insert(t) {
            queue.extend(fields_of(t)?.iter().map(|f| f.3).filter(|n| !n.is_empty()));
        }
    }
    let refs: Vec<String> = referenced.iter().map(|t| fields_of(t).map(|f| individual_json(t, f))).collect::<Option<_>>()?;
    let json = format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        individual_json(type_name, fields),
        refs.join(", ")
    );
    let digest = sha2::Sha256::digest(json.as_bytes());
    Some(format!("RIHS01_{}", digest.iter().map(|b| format!("{b:02x}")).collect::<String>()))
}

macro_rules! ros_message {
    ($t:ty, $pkg:literal, $name:literal) => {
        impl RosMessage for $t {
            const TYPE: (&'static str, &'static str) = ($pkg, $name);
        }
    };
}

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the clock's epoch (the Unix
/// epoch for the system clock, the simulation's start for `/clock`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, `0 … 999 999 999`.
    pub nanosec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the epoch (saturating at `i32::MAX` seconds).
    pub fn from_nanos(ns: i64) -> Self {
        let sec = ns.div_euclid(1_000_000_000).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
        Self { sec, nanosec: ns.rem_euclid(1_000_000_000) as u32 }
    }

    /// The time `t` seconds after the epoch, rounded to the nanosecond.
    pub fn from_seconds(t: f64) -> Self {
        Self::from_nanos((t * 1e9).round() as i64)
    }

    /// Nanoseconds since the epoch.
    pub fn nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    /// Seconds since the epoch.
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time of the data.
    pub stamp: Time,
    /// The frame the data are in.
    pub frame_id: String,
}

/// `geometry_msgs/msg/Point`, m.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion` (`w` last, as in ROS).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    /// The identity rotation (ROS's default is `w = 1`).
    fn default() -> Self {
        Self { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6×6 covariance of `(x, y, z, roll, pitch, yaw)` (`float64[36]`).
    pub covariance: [[f64; 6]; 6],
}

/// `geometry_msgs/msg/Twist`: linear (m/s) and angular (rad/s) velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Row-major 6×6 covariance (`float64[36]`).
    pub covariance: [[f64; 6]; 6],
}

/// `geometry_msgs/msg/TwistStamped` (what Jazzy's `diff_drive_controller` takes by default).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Stamp and frame (the body frame, `base_link`).
    pub header: Header,
    /// The twist.
    pub twist: Twist,
}

/// `nav_msgs/msg/Odometry`: the pose in `header.frame_id` (`odom`) and the twist in
/// `child_frame_id` (`base_link`, the body frame).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the pose's frame.
    pub header: Header,
    /// The body frame of the twist.
    pub child_frame_id: String,
    /// Pose of the child frame in the header's frame.
    pub pose: PoseWithCovariance,
    /// Velocity in the child frame.
    pub twist: TwistWithCovariance,
}

/// `sensor_msgs/msg/JointState`: positions (rad), velocities (rad/s) and efforts (N·m) by joint
/// name; any of the three arrays may be empty.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad.
    pub position: Vec<f64>,
    /// Velocities, rad/s.
    pub velocity: Vec<f64>,
    /// Efforts, N·m.
    pub effort: Vec<f64>,
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Label of the dimension.
    pub label: String,
    /// Its size.
    pub size: u32,
    /// Its stride.
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions (empty for a plain vector, as ros2_control's controllers send and accept).
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of `data`.
    pub data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`: the command of ros2_control's
/// `effort_controllers/JointGroupEffortController`, one effort per joint in the order of the
/// controller's `joints` parameter.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout (empty: a plain vector).
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// The transform.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`, on `/tf`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `rosgraph_msgs/msg/Clock`, on `/clock`: the simulation time that nodes with
/// `use_sim_time` follow.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// Simulation time.
    pub clock: Time,
}

/// `std_msgs/msg/Empty` (in IDL a struct needs a member: rosidl adds one `uint8`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Empty {
    /// rosidl's placeholder member.
    pub structure_needs_at_least_one_member: u8,
}

/// `diagnostic_msgs/msg/KeyValue`: one named value of a [`DiagnosticStatus`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// What the value is.
    pub key: String,
    /// The value, in words or digits.
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`: the state of one component, as ROS drivers publish
/// it on `/diagnostics` (level [`DiagnosticStatus::OK`], [`WARN`](DiagnosticStatus::WARN),
/// [`ERROR`](DiagnosticStatus::ERROR) or [`STALE`](DiagnosticStatus::STALE)).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of the four levels (`byte`: an octet on the wire).
    pub level: u8,
    /// The component, `node: part` by convention.
    pub name: String,
    /// The state in a few words.
    pub message: String,
    /// The hardware it describes (empty for software).
    pub hardware_id: String,
    /// Named values.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level: working as it should.
    pub const OK: u8 = 0;
    /// Level: working, with something to look at.
    pub const WARN: u8 = 1;
    /// Level: not working as it should.
    pub const ERROR: u8 = 2;
    /// Level: no recent information.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`, on `/diagnostics`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp of the report.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}

ros_message!(Odometry, "nav_msgs", "Odometry");
ros_message!(Twist, "geometry_msgs", "Twist");
ros_message!(TwistStamped, "geometry_msgs", "TwistStamped");
ros_message!(JointState, "sensor_msgs", "JointState");
ros_message!(Float64MultiArray, "std_msgs", "Float64MultiArray");
ros_message!(TfMessage, "tf2_msgs", "TFMessage");
ros_message!(Clock, "rosgraph_msgs", "Clock");
ros_message!(Empty, "std_msgs", "Empty");
ros_message!(KeyValue, "diagnostic_msgs", "KeyValue");
ros_message!(DiagnosticStatus, "diagnostic_msgs", "DiagnosticStatus");
ros_message!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");

/// The encapsulation header of little-endian plain CDR (XCDR1), as ROS 2 writes it.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A message that is not valid CDR of its type.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// Fewer than 4 bytes, or an encapsulation other than plain CDR.
    #[error("not CDR: encapsulation header {0:02x?} (expected 00 00 or 00 01 for plain CDR)")]
    Encapsulation(Vec<u8>),
    /// The body does not decode as the type.
    #[error("{0}")]
    Body(String),
}

/// A message as rosbag2 and DDS carry it: the 4-byte encapsulation header and its CDR body
/// (little endian).
pub fn encode<M: Serialize>(m: &M) -> Vec<u8> {
    let mut out = CDR_LE.to_vec();
    // Serialising plain structs of numbers, strings and sequences into a Vec cannot fail.
    let body = cdr_encoding::to_vec::<M, byteorder::LittleEndian>(m).expect("CDR serialisation of a ROS message");
    out.extend_from_slice(&body);
    out
}

/// Decodes a message with its encapsulation header (big- or little-endian plain CDR).
pub fn decode<M: DeserializeOwned>(bytes: &[u8]) -> Result<M, CdrError> {
    if bytes.len() < 4 || bytes[0] != 0 || bytes[1] > 1 {
        return Err(CdrError::Encapsulation(bytes[..bytes.len().min(4)].to_vec()));
    }
    let body = &bytes[4..];
    let r = if bytes[1] == 1 {
        cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(body)
    } else {
        cdr_encoding::from_bytes::<M, byteorder::BigEndian>(body)
    };
    r.map(|(m, _)| m).map_err(|e| CdrError::Body(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bytes of an Odometry against the plain-CDR layout (XCDR1, DDS-XTypes 1.3 §7.4.3):
    /// primitives aligned to their size from the start of the body, strings as a u32 length
    /// that counts the terminating NUL, fixed arrays without a length. 724 bytes, as Cyclone DDS
    /// writes the same message.
    #[test]
    fn odometry_bytes_follow_the_cdr_layout() {
        let mut o = Odometry {
            header: Header { stamp: Time { sec: 7, nanosec: 250_000_000 }, frame_id: "odom".into() },
            child_frame_id: "base_link".into(),
            ..Default::default()
        };
        o.pose.pose.position.x = 1.5;
        o.pose.pose.orientation = Quaternion { x: 0.0, y: 0.0, z: 0.25, w: 0.75 };
        o.pose.covariance[5][5] = 9.0;
        o.twist.twist.linear.x = 0.5;
        o.twist.twist.angular.z = -0.125;
        o.twist.covariance[0][1] = 3.0;
        let b = encode(&o);
        assert_eq!(b.len(), 724);
        assert_eq!(&b[..4], &CDR_LE);
        let body = &b[4..];
        let u32_at = |i: usize| u32::from_le_bytes(body[i..i + 4].try_into().unwrap());
        let f64_at = |i: usize| f64::from_le_bytes(body[i..i + 8].try_into().unwrap());
        assert_eq!((u32_at(0), u32_at(4)), (7, 250_000_000));
        assert_eq!(u32_at(8), 5);
        assert_eq!(&body[12..17], b"odom\0");
        assert_eq!(u32_at(20), 10); // after 3 bytes of padding to the next 4
        assert_eq!(&body[24..34], b"base_link\0");
        // Doubles start at the next multiple of 8: 40. Pose: position (3), orientation (4).
        assert_eq!(f64_at(40), 1.5);
        assert_eq!((f64_at(40 + 5 * 8), f64_at(40 + 6 * 8)), (0.25, 0.75));
        // Covariance: 36 doubles, row-major, no length.
        let cov = 40 + 7 * 8;
        assert_eq!(f64_at(cov + (5 * 6 + 5) * 8), 9.0);
        let twist = cov + 36 * 8;
        assert_eq!((f64_at(twist), f64_at(twist + 5 * 8)), (0.5, -0.125));
        assert_eq!(f64_at(twist + 6 * 8 + 8), 3.0);
        assert_eq!(twist + 6 * 8 + 36 * 8, body.len());
        // And back, also from big-endian CDR.
        assert_eq!(decode::<Odometry>(&b).unwrap(), o);
        let mut be = vec![0, 0, 0, 0];
        be.extend(cdr_encoding::to_vec::<Odometry, byteorder::BigEndian>(&o).unwrap());
        assert_eq!(decode::<Odometry>(&be).unwrap(), o);
        assert!(matches!(decode::<Odometry>(&[0, 7, 0, 0, 1]), Err(CdrError::Encapsulation(_))));
        assert!(matches!(decode::<Odometry>(&b[..100]), Err(CdrError::Body(_))));
    }

    /// A DiagnosticArray against the plain-CDR layout: the `byte` level is one octet, and the
    /// string after it starts at the next multiple of 4.
    #[test]
    fn diagnostic_array_bytes_follow_the_cdr_layout() {
        let a = DiagnosticArray {
            header: Header { stamp: Time { sec: 3, nanosec: 5 }, frame_id: String::new() },
            status: vec![DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "n".into(),
                message: "ab".into(),
                hardware_id: String::new(),
                values: vec![KeyValue { key: "k".into(), value: "42".into() }],
            }],
        };
        let b = encode(&a);
        let body = &b[4..];
        let u32_at = |i: usize| u32::from_le_bytes(body[i..i + 4].try_into().unwrap());
        assert_eq!((u32_at(0), u32_at(4)), (3, 5));
        assert_eq!(u32_at(8), 1); // frame_id "": its NUL only
        assert_eq!(body[12], 0);
        assert_eq!(u32_at(16), 1); // one status (after 3 bytes of padding)
        assert_eq!(body[20], 1); // level WARN, one octet
        assert_eq!((u32_at(24), &body[28..30]), (2, &b"n\0"[..])); // name at the next multiple of 4
        assert_eq!((u32_at(32), &body[36..39]), (3, &b"ab\0"[..]));
        assert_eq!(u32_at(40), 1); // hardware_id ""
        assert_eq!(u32_at(48), 1); // one key-value
        assert_eq!((u32_at(52), &body[56..58]), (2, &b"k\0"[..]));
        assert_eq!((u32_at(60), &body[64..67]), (3, &b"42\0"[..]));
        assert_eq!(body.len(), 67);
        assert_eq!(decode::<DiagnosticArray>(&b).unwrap(), a);
        assert_eq!(DiagnosticArray::dds_type_name(), "diagnostic_msgs::msg::dds_::DiagnosticArray_");
    }

    /// The hashes rosidl generates for Jazzy's message packages (from generated
    /// `*__description.c` files and rmw code that quote them).
    #[test]
    fn type_hashes_are_rosidls() {
        let published = [
            ("builtin_interfaces/msg/Time", "b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"),
            ("std_msgs/msg/Header", "f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"),
            ("geometry_msgs/msg/Point", "6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881"),
            ("geometry_msgs/msg/Quaternion", "8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684"),
            ("nav_msgs/msg/Odometry", "3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"),
            ("sensor_msgs/msg/JointState", "a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"),
            ("std_msgs/msg/MultiArrayDimension", "5e773a60a4c7fc8a54985f307c7837aa2994252a126c301957a24e31282c9cbe"),
            ("std_msgs/msg/MultiArrayLayout", "4c66e6f78e740ac103a94cf63259f968e48c617e7699e829b63c21a5cb50dac6"),
            ("std_msgs/msg/Float64MultiArray", "1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f"),
            ("rosgraph_msgs/msg/Clock", "692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564"),
        ];
        for (name, hex) in published {
            assert_eq!(type_hash(name).as_deref(), Some(format!("RIHS01_{hex}").as_str()), "{name}");
        }
        assert_eq!(Odometry::type_hash(), type_hash("nav_msgs/msg/Odometry").unwrap());
        assert_eq!(type_hash("nav_msgs/msg/Path"), None);
        // Every message type has a description whose references are all described.
        for name in [
            Twist::ros_type_name(),
            TwistStamped::ros_type_name(),
            TfMessage::ros_type_name(),
            Empty::ros_type_name(),
            DiagnosticArray::ros_type_name(),
        ] {
            assert!(type_hash(&name).is_some_and(|h| h.len() == 7 + 64), "{name}");
        }
    }

    #[test]
    fn names_and_times() {
        assert_eq!(Odometry::ros_type_name(), "nav_msgs/msg/Odometry");
        assert_eq!(Odometry::dds_type_name(), "nav_msgs::msg::dds_::Odometry_");
        assert_eq!(TfMessage::dds_type_name(), "tf2_msgs::msg::dds_::TFMessage_");
        let t = Time::from_seconds(1.999_999_999_6);
        assert_eq!((t.sec, t.nanosec), (2, 0));
        let t = Time::from_nanos(-1);
        assert_eq!((t.sec, t.nanosec), (-1, 999_999_999));
        assert_eq!(Time::from_seconds(12.345).nanos(), 12_345_000_000);
    }
}
