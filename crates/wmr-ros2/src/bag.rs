//! rosbag2 files in MCAP format (rosbag2's default storage since Iron) as logged runs for
//! `wmr train --bag` and `wmr identify --bag`: the same rows (`t, v, ω, τ_R, τ_L` at every
//! control tick) that a CSV log of `wmr run` gives, under the same rules.
//!
//! **Rows.** Each message of the *velocity* topic is a tick: `/odom` (`nav_msgs/Odometry`, its
//! twist) by default, or `/joint_states` (`sensor_msgs/JointState`, the wheel speeds through
//! the nominal geometry, MODEL S-2) with [`VelocitySource::JointStates`]. Its time is the
//! header stamp, relative to the first tick's (stamps must increase). The
//! torque of the tick, held over the period that starts there:
//! - [`TorqueSource::EffortTopic`] (default): the first effort command
//!   (`std_msgs/Float64MultiArray`, `[left, right]` as ros2_control's
//!   `JointGroupEffortController` takes them) logged after the tick's message and before the next
//!   tick's — the command that answered that state; a tick that none answered keeps the
//!   previous command (ros2_control holds the last one); ticks before the first command are
//!   dropped.
//! - [`TorqueSource::JointStates`]: the `effort` of the next `/joint_states` logged after the
//!   tick's message (a robot driven by `/cmd_vel` whose hardware interface reports measured
//!   efforts: a state reports the effort that acted up to it, as `wmr-ros2 sim` publishes it).
//!   The last tick has no such report and is dropped.
//!
//! Messages must be CDR (`message_encoding = "cdr"`), as rosbag2 writes them; compressed chunks
//! need the crate feature `zstd` (a C build) — or record with `--storage-preset-profile
//! fastwrite`, which writes none.
//!
//! **Checks** (issue 26; docs/ros2.md §8): a regular file of at most [`MAX_BAG_BYTES`], streamed;
//! every record length against what is left of the file and of its chunk; the CRCs of the
//! chunks, the data section and the summary where the file has them; the values against the
//! physical bounds of [`Logged`]; and a panic of the MCAP parser, should one remain, caught at
//! [`read_training_rows`]'s boundary. Every error is an [`InputError`] naming the file.

use crate::convert::WheelJoints;
use crate::msg::{self, RosMessage};
use mcap::records::{op, MessageHeader, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use nalgebra::Vector2;
use std::cell::{Cell, RefCell};
use std::collections::HashSet;
use std::io::Read;
use std::path::Path;
use std::sync::Arc;
use wmr_core::params::RobotParams;
use wmr_sim::error::{InputError, InputIssue};
use wmr_sim::log::{LogRow, Logged};

/// Largest bag [`read_training_rows`] reads: 16 GiB. The file is streamed, not read whole, so
/// memory is the largest record (at most [`MAX_RECORD_BYTES`]) plus the ticks kept, whatever
/// else the bag holds; the cap bounds the time a mistaken or hostile input takes and the ticks:
/// 16 GiB is about 16 million ticks of odometry, joint states and effort commands (about 1 kB
/// each), the order of the 4 GiB cap on CSV logs ([`wmr_sim::io::MAX_CSV_BYTES`]). A larger bag
/// is refused with a message that says how to keep only the topics wmr reads (`mcap filter`).
pub const MAX_BAG_BYTES: u64 = 16 << 30;

/// Largest record held in memory at once, bytes: a chunk (rosbag2 writes chunks of about 4 MiB
/// by default) or a message outside chunks; never more than the rest of the file.
pub const MAX_RECORD_BYTES: u64 = 1 << 30;

/// At most this many topics are named by the error for a topic without messages.
const TOPICS_LISTED: usize = 10;

/// Where a tick's body velocity comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VelocitySource {
    /// The odometry twist.
    #[default]
    Odometry,
    /// The wheel speeds of the joint states (nominal geometry).
    JointStates,
}

/// Where a tick's torques come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TorqueSource {
    /// The effort commands.
    #[default]
    EffortTopic,
    /// The joint states' efforts.
    JointStates,
}

/// The topics of a bag and how to read them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BagTopics {
    /// Odometry topic.
    pub odom: String,
    /// Joint states topic.
    pub joint_states: String,
    /// Effort command topic.
    pub effort: String,
    /// The wheel joints.
    pub joints: WheelJoints,
    /// Velocity source.
    pub velocity: VelocitySource,
    /// Torque source.
    pub torque: TorqueSource,
}

impl Default for BagTopics {
    fn default() -> Self {
        Self {
            odom: "/odom".into(),
            joint_states: "/joint_states".into(),
            effort: "/effort_controller/commands".into(),
            joints: WheelJoints::default(),
            velocity: VelocitySource::default(),
            torque: TorqueSource::default(),
        }
    }
}

impl BagTopics {
    /// The velocity topic and its type.
    fn velocity_topic(&self) -> (&str, String) {
        match self.velocity {
            VelocitySource::Odometry => (self.odom.as_str(), msg::Odometry::ros_type_name()),
            VelocitySource::JointStates => (self.joint_states.as_str(), msg::JointState::ros_type_name()),
        }
    }

    /// The torque topic.
    fn torque_topic(&self) -> &str {
        match self.torque {
            TorqueSource::EffortTopic => &self.effort,
            TorqueSource::JointStates => &self.joint_states,
        }
    }
}

fn issue(file: &str, key: String, value: Option<String>, expected: String) -> InputError {
    InputError::one(file, InputIssue { key, value, expected, line: None })
}

enum Event {
    Tick { stamp_ns: i64, nu: Vector2<f64> },
    Effort(Vector2<f64>),
    JointEffort(Vector2<f64>),
}

/// Reads a bag's ticks as log rows (`t`, `nu`, `torque`; the rest default), in tick order.
///
/// The file must be a regular file of at most [`MAX_BAG_BYTES`]; it is streamed. Every record
/// length is checked against what is left of the file (and of its chunk), and every CRC the
/// file has (chunks, data section, summary section; zero means "not computed") is checked.
/// Values beyond the physical bounds of [`Logged`] are refused. Any error — a panic of the MCAP
/// parser too, which no known input causes — is an [`InputError`] naming the file.
pub fn read_training_rows(path: &Path, topics: &BagTopics, geometry: &RobotParams) -> Result<Vec<LogRow>, InputError> {
    let file = path.display().to_string();
    match panic_as_error(|| read_rows(path, &file, topics, geometry)) {
        Ok(result) => result,
        Err(what) => Err(issue(
            &file,
            "MCAP".into(),
            Some(what),
            "a file the MCAP reader can parse (it panicked on this one: a defect of wmr or of the mcap crate; please report it with the file)"
                .into(),
        )),
    }
}

thread_local! {
    /// Whether [`panic_as_error`] is running on this thread: then the panic hook records the
    /// panic in [`CAUGHT`] instead of printing it.
    static CATCHING: Cell<bool> = const { Cell::new(false) };
    /// The message and place of the last panic caught on this thread.
    static CAUGHT: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Runs `f`, turning a panic into `Err(message and place)` without the panic hook's message on
/// stderr. The hook is replaced once per process by one that keeps quiet only on a thread
/// inside this function and hands every other panic to the hook it replaced, so panics
/// elsewhere (other threads, other code) are reported as before.
fn panic_as_error<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if CATCHING.with(Cell::get) {
                let at = info.location().map_or(String::new(), |l| format!(" (at {}:{})", l.file(), l.line()));
                CAUGHT.with(|c| *c.borrow_mut() = Some(format!("{}{at}", payload_text(info.payload()))));
            } else {
                previous(info);
            }
        }));
    });
    let outer = CATCHING.with(|c| c.replace(true));
    // Nothing `f` touched is used after a panic: the reader's state is dropped with it.
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    CATCHING.with(|c| c.set(outer));
    r.map_err(|payload| CAUGHT.with(|c| c.borrow_mut().take()).unwrap_or_else(|| payload_text(&*payload)))
}

fn payload_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_else(|| "a panic".into())
}

fn read_rows(path: &Path, file: &str, topics: &BagTopics, geometry: &RobotParams) -> Result<Vec<LogRow>, InputError> {
    let mut ticks = Ticks::new(file, topics, geometry);
    for_each_message(path, file, topics, &mut |channel, header, data| ticks.message(channel, header, data))?;
    ticks.rows()
}

/// A place in the file for an error message, formatted only when there is an error.
type Key<'k> = &'k dyn Fn() -> String;

/// What [`for_each_message`] hands on for each message.
type Visit<'v> = dyn FnMut(&mcap::Channel<'static>, &MessageHeader, &[u8]) -> Result<(), InputError> + 'v;

/// A record's place in the file, for messages: its index among the top-level records and the
/// byte it starts at.
#[derive(Clone, Copy)]
struct At {
    record: u64,
    offset: u64,
}

impl At {
    /// `MCAP record 3 (a chunk at byte 1234)`, with `what` = `"a chunk "`.
    fn key(self, what: &str) -> String {
        format!("MCAP record {} ({what}at byte {})", self.record, self.offset)
    }
}

/// The name of a record's opcode (MCAP specification, "Records").
fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        0x80.. => "private",
        _ => "unknown",
    }
}

/// Opens a bag: a regular file (never blocking on a FIFO), at most [`MAX_BAG_BYTES`]; its size.
fn open_bag(path: &Path, file: &str, topics: &BagTopics) -> Result<(wmr_sim::io::InputReader, u64), InputError> {
    let input = wmr_sim::io::open_input(path, MAX_BAG_BYTES, u64::MAX).map_err(|e| InputError::io(path, e))?;
    let size = std::fs::metadata(path).map_err(|e| InputError::io(path, e))?.len();
    if size > MAX_BAG_BYTES {
        let wanted = [topics.velocity_topic().0, topics.torque_topic()];
        let wanted = if wanted[0] == wanted[1] { wanted[0].to_string() } else { wanted.join("|") };
        return Err(issue(
            file,
            "size".into(),
            Some(format!("{size} bytes")),
            format!(
                "at most {} GiB, the most wmr reads from a bag: keep only the topics it reads, e.g. with the mcap CLI, `mcap filter {file} -o small.mcap -y '^({wanted})$'`",
                MAX_BAG_BYTES >> 30
            ),
        ));
    }
    Ok((input, size))
}

/// Streams the bag's messages, in file order, to `visit` with their channels. Record lengths are
/// checked against what is left of the file before anything is allocated for them (the mcap
/// crate's own check is off in its streaming readers: issue 26, item 8), and the CRCs of the
/// chunks, the data section and the summary section are checked where the file has them.
/// Records other than schemas, channels, messages and chunks are skipped unparsed, and so is
/// the summary (which repeats schemas and channels); the footer and the end magic must be there.
fn for_each_message(path: &Path, file: &str, topics: &BagTopics, visit: &mut Visit) -> Result<(), InputError> {
    let (mut input, size) = open_bag(path, file, topics)?;
    let limit = usize::try_from(size.min(MAX_RECORD_BYTES)).unwrap_or(usize::MAX);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_record_length_limit(limit)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true),
    );
    let mut channels = Channels::default();
    let mut at = At { record: 0, offset: mcap::MAGIC.len() as u64 };
    let mut in_summary = false;
    // The file's first bytes, for an error about its magic.
    let mut head: Vec<u8> = Vec::new();
    while let Some(event) = reader.next_event() {
        let event = event.map_err(|e| match e {
            mcap::McapError::UnexpectedEof | mcap::McapError::BadMagic if at.record == 0 && !head.starts_with(mcap::MAGIC) => {
                not_mcap(file, &head)
            }
            // The reader's limit is what is left of the file (or MAX_RECORD_BYTES).
            mcap::McapError::RecordTooLarge { opcode, len } => issue(
                file,
                at.key(""),
                Some(format!("a record of {len} bytes (opcode {opcode:#04x}, {})", record_name(opcode))),
                format!(
                    "at most the {} bytes left in the file after its opcode and length, and at most {} MiB (a recording cut short? \
                     `mcap recover FILE -o OUT.mcap`, of the mcap CLI, rewrites what it holds)",
                    size.saturating_sub(at.offset + 9),
                    MAX_RECORD_BYTES >> 20
                ),
            ),
            e => mcap_error(file, &at.key(""), e),
        })?;
        match event {
            LinearReadEvent::ReadRequest(n) => {
                let buf = reader.insert(n);
                let got = read_some(&mut input, buf).map_err(|e| InputError::io(path, e))?;
                if head.len() < 16 {
                    head.extend(buf[..got].iter().take(16 - head.len()));
                }
                reader.notify_read(got);
            }
            LinearReadEvent::Record { opcode, data } => {
                let here = at;
                at = At { record: at.record + 1, offset: at.offset + 9 + data.len() as u64 };
                match opcode {
                    op::DATA_END => in_summary = true,
                    _ if in_summary => {}
                    op::CHUNK => chunk(file, here, data, &mut channels, visit)?,
                    _ => channels.take(file, &|| here.key(""), opcode, data, visit)?,
                }
            }
        }
    }
    Ok(())
}

/// A file that does not start with the MCAP magic, by its first bytes.
fn not_mcap(file: &str, head: &[u8]) -> InputError {
    let (value, hint) = if head.is_empty() {
        ("an empty file".to_string(), "")
    } else if head.starts_with(b"SQLite format 3") {
        (
            "an SQLite database".to_string(),
            ": rosbag2's sqlite3 storage is not read; record with `ros2 bag record -s mcap`, or convert the bag with `ros2 bag convert`",
        )
    } else {
        (format!("a file starting with {:?}", String::from_utf8_lossy(&head[..head.len().min(8)])), "")
    };
    issue(
        file,
        "MCAP magic".into(),
        Some(value),
        format!(
            "an MCAP file, starting with the 8 bytes \\x89MCAP0\\r\\n (the .mcap file inside the folder `ros2 bag record` makes){hint}"
        ),
    )
}

/// One `read`, retried when interrupted (zero bytes is the end of the file).
fn read_some(input: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match input.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            r => return r,
        }
    }
}

/// A chunk record: its CRC checked, then its records, each length checked against what is left
/// of the chunk.
fn chunk(file: &str, at: At, body: &[u8], channels: &mut Channels, visit: &mut Visit) -> Result<(), InputError> {
    let key = at.key("a chunk ");
    let Record::Chunk { header, data } = mcap::parse_record(op::CHUNK, body).map_err(|e| mcap_error(file, &key, e))? else {
        return Ok(());
    };
    if !header.compression.is_empty() {
        return compressed_chunk(file, &key, header, &data, channels, visit);
    }
    if header.uncompressed_size != data.len() as u64 {
        return Err(issue(
            file,
            key,
            Some(format!("uncompressed_size {} with {} bytes of records", header.uncompressed_size, data.len())),
            "an uncompressed chunk whose uncompressed_size is the length of its records".into(),
        ));
    }
    if header.uncompressed_crc != 0 {
        let crc = crc32fast::hash(&data);
        if crc != header.uncompressed_crc {
            return Err(issue(
                file,
                key,
                Some(format!("records with CRC {crc:08X} under a chunk CRC of {:08X}", header.uncompressed_crc)),
                "a chunk whose records have its CRC (the file is corrupted)".into(),
            ));
        }
    }
    let mut rest: &[u8] = &data;
    let mut j = 0;
    while !rest.is_empty() {
        let key = &key;
        let inner = move || format!("{key} record {j} in it");
        if rest.len() < 9 {
            return Err(issue(
                file,
                inner(),
                Some(format!("{} bytes", rest.len())),
                "a record: an opcode and a 64-bit length, 9 bytes".into(),
            ));
        }
        let mut len = [0u8; 8];
        len.copy_from_slice(&rest[1..9]);
        let (opcode, len, left) = (rest[0], u64::from_le_bytes(len), rest.len() - 9);
        if len > left as u64 {
            return Err(issue(
                file,
                inner(),
                Some(format!("a record of {len} bytes (opcode {opcode:#04x}, {})", record_name(opcode))),
                format!("a record within its chunk: at most the {left} bytes left in it"),
            ));
        }
        let (record, tail) = rest[9..].split_at(len as usize);
        channels.take(file, &inner, opcode, record, visit)?;
        rest = tail;
        j += 1;
    }
    Ok(())
}

/// A compressed chunk (feature `zstd`): decompressed by the mcap crate, which checks its CRC.
#[cfg(feature = "zstd")]
fn compressed_chunk(
    file: &str,
    key: &str,
    header: mcap::records::ChunkHeader,
    data: &[u8],
    channels: &mut Channels,
    visit: &mut Visit,
) -> Result<(), InputError> {
    if header.uncompressed_size > MAX_RECORD_BYTES {
        return Err(issue(
            file,
            key.into(),
            Some(format!("uncompressed_size {}", header.uncompressed_size)),
            format!("a chunk of at most {} MiB uncompressed", MAX_RECORD_BYTES >> 20),
        ));
    }
    let records = mcap::read::ChunkReader::new(header, data).map_err(|e| mcap_error(file, key, e))?;
    for (j, r) in records.enumerate() {
        let inner = move || format!("{key} record {j} in it");
        let r = r.map_err(|e| mcap_error(file, &inner(), e))?;
        channels.take_record(file, &inner, r, visit)?;
    }
    Ok(())
}

/// Without the feature `zstd`: an error that says how to read the bag.
#[cfg(not(feature = "zstd"))]
fn compressed_chunk(
    file: &str,
    key: &str,
    header: mcap::records::ChunkHeader,
    _data: &[u8],
    _channels: &mut Channels,
    _visit: &mut Visit,
) -> Result<(), InputError> {
    Err(mcap_error(file, key, mcap::McapError::UnsupportedCompression(header.compression)))
}

/// The schemas and channels read so far (the mcap crate's bookkeeping: a schema or channel
/// defined twice must be defined the same way).
#[derive(Default)]
struct Channels(mcap::read::ChannelAccumulator<'static>);

impl Channels {
    /// A record of the data section or of a chunk: schemas and channels are recorded, messages
    /// handed to `visit` with their channel; other records are skipped unparsed.
    fn take(&mut self, file: &str, key: Key, opcode: u8, data: &[u8], visit: &mut Visit) -> Result<(), InputError> {
        if !matches!(opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE) {
            return Ok(());
        }
        let record = mcap::parse_record(opcode, data).map_err(|e| mcap_error(file, &key(), e))?;
        self.take_record(file, key, record, visit)
    }

    fn take_record(&mut self, file: &str, key: Key, record: Record<'_>, visit: &mut Visit) -> Result<(), InputError> {
        let r = match record {
            Record::Schema { header, data } => self.0.add_schema_from_slice(header, &data),
            Record::Channel(c) => self.0.add_channel(c),
            Record::Message { header, data } => {
                let Some(channel) = self.0.get(header.channel_id) else {
                    return Err(issue(
                        file,
                        key(),
                        Some(format!("a message on channel {}", header.channel_id)),
                        "messages on channels defined before them".into(),
                    ));
                };
                return visit(&channel, &header, &data);
            }
            _ => Ok(()),
        };
        r.map_err(|e| mcap_error(file, &key(), e))
    }
}

/// The ticks of a bag, collected message by message ([`Ticks::message`]) and then paired with
/// their torques ([`Ticks::rows`]).
struct Ticks<'a> {
    file: &'a str,
    topics: &'a BagTopics,
    geometry: &'a RobotParams,
    events: Vec<(u64, usize, Event)>,
    /// Messages read on the velocity topic, the effort topic, and the joint states for their efforts.
    counts: [usize; 3],
    /// Every message of the bag so far, for the order of events.
    messages: usize,
    /// The channels with messages, and their topics (each once) in the order of their first message.
    channels_seen: HashSet<u16>,
    topics_seen: Vec<Arc<str>>,
    topic_set: HashSet<Arc<str>>,
}

impl<'a> Ticks<'a> {
    fn new(file: &'a str, topics: &'a BagTopics, geometry: &'a RobotParams) -> Self {
        Self {
            file,
            topics,
            geometry,
            events: Vec::new(),
            counts: [0; 3],
            messages: 0,
            channels_seen: HashSet::new(),
            topics_seen: Vec::new(),
            topic_set: HashSet::new(),
        }
    }

    /// One message of the bag, in file order: decoded, checked and kept if it is on a topic read.
    fn message(&mut self, channel: &mcap::Channel<'static>, header: &MessageHeader, data: &[u8]) -> Result<(), InputError> {
        let (file, topics) = (self.file, self.topics);
        let i = self.messages;
        self.messages += 1;
        let topic = channel.topic.as_str();
        if self.channels_seen.insert(channel.id) && !self.topic_set.contains(topic) {
            let t: Arc<str> = Arc::from(topic);
            self.topic_set.insert(t.clone());
            self.topics_seen.push(t);
        }
        let (vel_topic, vel_type) = topics.velocity_topic();
        let wanted_joint_efforts = topics.torque == TorqueSource::JointStates && topic == topics.joint_states;
        let is_effort = topic == topics.effort && topics.torque == TorqueSource::EffortTopic;
        if topic != vel_topic && !is_effort && !wanted_joint_efforts {
            return Ok(());
        }
        let index = if topic == vel_topic {
            self.counts[0]
        } else if is_effort {
            self.counts[1]
        } else {
            self.counts[2]
        };
        let key = |what: &str| format!("{topic} message {index}{what}");
        if channel.message_encoding != "cdr" {
            return Err(issue(
                file,
                key(" encoding"),
                Some(format!("\"{}\"", channel.message_encoding)),
                "\"cdr\" (rosbag2's encoding)".into(),
            ));
        }
        let check_type = |expected: String| -> Result<(), InputError> {
            match &channel.schema {
                Some(s) if s.name != expected => {
                    Err(issue(file, format!("{topic} type"), Some(format!("\"{}\"", s.name)), format!("\"{expected}\"")))
                }
                _ => Ok(()),
            }
        };
        let decode_err = |e: msg::CdrError| issue(file, key(""), None, format!("a CDR-encoded message of its type ({e})"));
        let finite = |name: &str, v: Vector2<f64>| -> Result<Vector2<f64>, InputError> {
            match v.iter().find(|x| !x.is_finite()) {
                Some(bad) => Err(issue(file, key(&format!(" {name}")), Some(format!("{bad:?}")), "a finite number".into())),
                None => Ok(v),
            }
        };
        // Within the physical bounds of a logged run (wmr_sim::log::Logged).
        let bounded = |name: &str, x: f64, bound: Logged, shown: &dyn Fn() -> String| -> Result<f64, InputError> {
            bound.check(x).map_err(|expected| issue(file, key(&format!(" {name}")), Some(shown()), expected))
        };
        let torques = |name: &str, tau: Vector2<f64>| -> Result<Vector2<f64>, InputError> {
            for x in tau.iter() {
                bounded(name, *x, Logged::Torque, &|| format!("{x:?}"))?;
            }
            Ok(tau)
        };
        // `velocity` or `effort` of the two wheel joints, by name.
        let joint = |j: &msg::JointState, field: &str| -> Result<Vector2<f64>, InputError> {
            let values = if field == "velocity" { &j.velocity } else { &j.effort };
            let v = topics.joints.pick(j, values).ok_or_else(|| {
                issue(
                    file,
                    key(&format!(" {field}")),
                    Some(format!("names {:?}, {} {field} values", j.name, values.len())),
                    format!("a {field} for each of the joints {:?}", topics.joints.names()),
                )
            })?;
            finite(field, v)
        };
        let stamp = |t: &msg::Time| -> Result<i64, InputError> {
            if t.nanosec >= 1_000_000_000 {
                return Err(issue(file, key(" header.stamp.nanosec"), Some(t.nanosec.to_string()), "0 … 999 999 999".into()));
            }
            Ok(t.nanos())
        };
        let log_time = header.log_time;
        if topic == vel_topic {
            check_type(vel_type)?;
            let (stamp, nu) = match topics.velocity {
                VelocitySource::Odometry => {
                    let o: msg::Odometry = msg::decode(data).map_err(decode_err)?;
                    let nu = crate::convert::nu_of(&o);
                    bounded("twist.twist.linear.x", nu[0], Logged::Speed, &|| format!("{:?}", nu[0]))?;
                    bounded("twist.twist.angular.z", nu[1], Logged::YawRate, &|| format!("{:?}", nu[1]))?;
                    (stamp(&o.header.stamp)?, nu)
                }
                VelocitySource::JointStates => {
                    let j: msg::JointState = msg::decode(data).map_err(decode_err)?;
                    let phi = joint(&j, "velocity")?;
                    let nu = wmr_core::kinematics::body_velocity(self.geometry, phi);
                    let shown = || {
                        format!("wheel speeds {:?} rad/s, a body velocity (v, ω) = ({:?} m/s, {:?} rad/s)", [phi[1], phi[0]], nu[0], nu[1])
                    };
                    bounded("velocity", nu[0], Logged::Speed, &shown)?;
                    bounded("velocity", nu[1], Logged::YawRate, &shown)?;
                    (stamp(&j.header.stamp)?, nu)
                }
            };
            self.events.push((log_time, i, Event::Tick { stamp_ns: stamp, nu }));
            self.counts[0] += 1;
        }
        if is_effort {
            check_type(msg::Float64MultiArray::ros_type_name())?;
            let e: msg::Float64MultiArray = msg::decode(data).map_err(decode_err)?;
            let tau = topics
                .joints
                .from_efforts(&e)
                .ok_or_else(|| issue(file, key(" data"), Some(format!("{:?}", e.data)), "two efforts, [left, right]".into()))?;
            let tau = torques("data", finite("data", tau)?)?;
            self.events.push((log_time, i, Event::Effort(tau)));
            self.counts[1] += 1;
        }
        if wanted_joint_efforts {
            check_type(msg::JointState::ros_type_name())?;
            let j: msg::JointState = msg::decode(data).map_err(decode_err)?;
            // Sorted before a tick of the same message: a state's effort answers the tick before.
            let tau = torques("effort", joint(&j, "effort")?)?;
            self.events.push((log_time, i, Event::JointEffort(tau)));
            self.counts[2] += 1;
        }
        Ok(())
    }

    /// The rows: each tick with the torque that answered it (module docs).
    fn rows(self) -> Result<Vec<LogRow>, InputError> {
        let (file, topics) = (self.file, self.topics);
        let (vel_topic, _) = topics.velocity_topic();
        for (topic, n) in [(vel_topic, self.counts[0]), (topics.torque_topic(), self.counts[1] + self.counts[2])] {
            if n == 0 {
                return Err(issue(file, format!("topic {topic}"), None, format!("messages on {topic} (the bag has {})", self.listed())));
            }
        }
        let mut events = self.events;
        // Log order; a joint state's effort sorts before a tick logged at the same time.
        events.sort_by_key(|(t, i, e)| (*t, matches!(e, Event::Tick { .. }), *i));
        let mut rows: Vec<LogRow> = Vec::new();
        let mut held: Option<Vector2<f64>> = None;
        let mut open: Option<(i64, Vector2<f64>, Option<Vector2<f64>>)> = None; // the last tick, and what answered it
        let mut first_stamp: Option<i64> = None;
        let mut last_stamp: Option<i64> = None;
        let mut push = |rows: &mut Vec<LogRow>, stamp: i64, nu: Vector2<f64>, tau: Vector2<f64>| -> Result<(), InputError> {
            let s0 = *first_stamp.get_or_insert(stamp);
            if let Some(l) = last_stamp {
                if stamp <= l {
                    return Err(issue(
                        file,
                        format!("{vel_topic} stamps"),
                        Some(format!("{} s after {} s", stamp as f64 * 1e-9, l as f64 * 1e-9)),
                        "increasing stamps".into(),
                    ));
                }
            }
            last_stamp = Some(stamp);
            rows.push(LogRow { t: (stamp - s0) as f64 / 1e9, nu: nu.into(), torque: tau.into(), ..LogRow::default() });
            Ok(())
        };
        for (_, _, e) in events {
            match e {
                Event::Tick { stamp_ns, nu } => {
                    // The previous tick: its answer, else the command held since before it.
                    if let Some((s, n, answer)) = open.take() {
                        if let Some(tau) = answer.or(held) {
                            push(&mut rows, s, n, tau)?;
                        }
                    }
                    open = Some((stamp_ns, nu, None));
                }
                Event::Effort(tau) | Event::JointEffort(tau) => {
                    if let Some((_, _, answer @ None)) = &mut open {
                        *answer = Some(tau);
                    }
                    held = Some(tau);
                }
            }
        }
        // The last tick: a command answered it or is held; a joint state after it must report it.
        if let Some((s, n, answer)) = open {
            let tau = match topics.torque {
                TorqueSource::EffortTopic => answer.or(held),
                TorqueSource::JointStates => answer,
            };
            if let Some(tau) = tau {
                push(&mut rows, s, n, tau)?;
            }
        }
        Ok(rows)
    }

    /// The bag's topics with messages, in words: their number and the first few.
    fn listed(&self) -> String {
        let n = self.topics_seen.len();
        if n == 0 {
            return "no messages".into();
        }
        let first: Vec<&str> = self.topics_seen.iter().take(TOPICS_LISTED).map(|t| &**t).collect();
        let more = if n > TOPICS_LISTED { format!(", and {} more", n - TOPICS_LISTED) } else { String::new() };
        format!("{n} topic{} with messages: {}{more}", if n == 1 { "" } else { "s" }, first.join(", "))
    }
}

/// An error of the MCAP layer at `key`, with its causes and, where one helps, a hint.
fn mcap_error(file: &str, key: &str, e: mcap::McapError) -> InputError {
    use mcap::McapError as E;
    let hint = match &e {
        E::UnsupportedCompression(_) | E::DecompressionError(_) => {
            " (this build reads uncompressed MCAP only: record with `ros2 bag record -s mcap --storage-preset-profile fastwrite`, or build wmr-ros2 with the feature `zstd`)"
        }
        E::UnexpectedEof => {
            " (the file ends inside a record: a recording cut short? `mcap recover FILE -o OUT.mcap`, of the mcap CLI, rewrites what it holds)"
        }
        E::BadChunkCrc { .. } | E::BadDataCrc { .. } | E::BadSummaryCrc { .. } => " (the file is corrupted: a CRC does not match the bytes it covers)",
        _ => "",
    };
    let mut text = e.to_string();
    let mut source = std::error::Error::source(&e);
    while let Some(s) = source {
        text.push_str(&format!(": {s}"));
        source = s.source();
    }
    issue(file, key.into(), Some(text), format!("a readable rosbag2 MCAP file{hint}"))
}

/// How [`write_rows_with`] lays out a bag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriteOptions {
    /// Messages in chunks (the mcap crate's default, and rosbag2's with its default storage
    /// profile); `false`: every record at the top level, no chunk.
    pub chunked: bool,
    /// CRCs of the chunks, the data section and the summary section; `false` writes zeros ("not
    /// computed"). `chunked: false, crcs: false` is what rosbag2 writes with
    /// `--storage-preset-profile fastwrite` ([`WriteOptions::FASTWRITE`]).
    pub crcs: bool,
    /// Other topics, as a bag records topics wmr does not read: `/other/K` for K = 0, 1, …, each
    /// with its own schema and one message, written before the rows.
    pub other_topics: usize,
}

impl WriteOptions {
    /// rosbag2's `fastwrite` storage preset: no chunks, no CRCs.
    pub const FASTWRITE: Self = Self { chunked: false, crcs: false, other_topics: 0 };
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self { chunked: true, crcs: true, other_topics: 0 }
    }
}

/// Writes log rows as a rosbag2 MCAP file that [`read_training_rows`] reads back as the same
/// rows (for converting a `wmr run` CSV log, and for tests): at each row a `JointState` (wheel
/// speeds on `geometry`, and as efforts the torques of the row before, which acted up to this
/// one), an `Odometry` (pose and twist) and then, 1 µs later in log time, the effort command.
/// Stamps are the rows' times; uncompressed; [`WriteOptions::default`].
pub fn write_rows(path: &Path, rows: &[LogRow], topics: &BagTopics, geometry: &RobotParams) -> Result<(), String> {
    write_rows_with(path, rows, topics, geometry, &WriteOptions::default())
}

/// [`write_rows`] with the layout of `options`.
pub fn write_rows_with(
    path: &Path,
    rows: &[LogRow],
    topics: &BagTopics,
    geometry: &RobotParams,
    options: &WriteOptions,
) -> Result<(), String> {
    let err = |e: mcap::McapError| format!("{}: {e}", path.display());
    // Written whole or not at all: a temporary file renamed into place.
    let mut file = wmr_sim::io::AtomicFile::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let layout = mcap::WriteOptions::new()
        .compression(None)
        .profile("ros2")
        .use_chunks(options.chunked)
        .calculate_chunk_crcs(options.crcs)
        .calculate_data_section_crc(options.crcs)
        .calculate_summary_section_crc(options.crcs);
    let mut w = mcap::Writer::with_options(file.writer(), layout).map_err(err)?;
    let channel = |w: &mut mcap::Writer<_>, topic: &str, ty: String| -> Result<u16, String> {
        let schema = w.add_schema(&ty, "ros2msg", b"").map_err(err)?;
        w.add_channel(schema, topic, "cdr", &Default::default()).map_err(err)
    };
    for k in 0..options.other_topics {
        let id = channel(&mut w, &format!("/other/{k}"), format!("wmr_test/msg/Other{k}"))?;
        let header = mcap::records::MessageHeader { channel_id: id, sequence: 0, log_time: 0, publish_time: 0 };
        w.write_to_known_channel(&header, &msg::encode(&msg::Empty::default())).map_err(err)?;
    }
    let odom = channel(&mut w, &topics.odom, msg::Odometry::ros_type_name())?;
    let joints = channel(&mut w, &topics.joint_states, msg::JointState::ros_type_name())?;
    let effort = channel(&mut w, &topics.effort, msg::Float64MultiArray::ros_type_name())?;
    for (i, r) in rows.iter().enumerate() {
        let stamp = msg::Time::from_seconds(r.t);
        let log = stamp.nanos() as u64 + 1_000_000_000;
        let nu = Vector2::from(r.nu);
        let tau = Vector2::from(r.torque);
        let pose = wmr_core::kinematics::Pose::new(r.pose[0], r.pose[1], r.pose[2]);
        let phi = wmr_core::kinematics::wheel_speeds(geometry, nu);
        let acted = if i == 0 { Vector2::zeros() } else { Vector2::from(rows[i - 1].torque) };
        let messages = [
            (joints, log, msg::encode(&topics.joints.joint_state(stamp, Vector2::zeros(), phi, acted))),
            (odom, log, msg::encode(&crate::convert::odometry(stamp, "odom", "base_link", &pose, nu))),
            (effort, log + 1_000, msg::encode(&topics.joints.efforts(tau))),
        ];
        for (channel_id, log_time, data) in messages {
            let header = mcap::records::MessageHeader { channel_id, sequence: i as u32, log_time, publish_time: log_time };
            w.write_to_known_channel(&header, &data).map_err(err)?;
        }
    }
    w.finish().map_err(err)?;
    drop(w);
    file.commit().map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<LogRow> {
        (0..40)
            .map(|k| {
                let t = k as f64 * 0.01;
                LogRow { t, nu: [0.2 + 0.1 * t, 0.3 * t], torque: [0.5 - t, 0.25 + t], ..LogRow::default() }
            })
            .collect()
    }

    /// A panic inside [`panic_as_error`] is an `Err` with its message and place (which the panic
    /// hook records instead of printing); a value passes through; nested calls restore the flag.
    #[test]
    fn a_panic_becomes_an_error_with_its_message() {
        let e = panic_as_error(|| -> () { panic!("boom {}", 7) }).unwrap_err();
        assert!(e.contains("boom 7") && e.contains("bag.rs"), "{e}");
        assert_eq!(panic_as_error(|| 5), Ok(5));
        let inner = panic_as_error(|| panic_as_error(|| -> () { panic!("inner") }).unwrap_err()).unwrap();
        assert!(inner.contains("inner"), "{inner}");
        assert!(!CATCHING.with(Cell::get));
    }

    /// Every source reads back the rows written: velocities from the odometry exactly, from the
    /// wheel speeds to rounding; torques from the commands, or from the next joint state's
    /// report (then the last tick, which none reports, is dropped).
    #[test]
    fn every_source_reads_back_the_rows() {
        let dir = std::env::temp_dir().join(format!("wmr-ros2-bag-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let g = RobotParams::default();
        let path = dir.join("b.mcap");
        write_rows(&path, &rows(), &BagTopics::default(), &g).unwrap();
        for velocity in [VelocitySource::Odometry, VelocitySource::JointStates] {
            for torque in [TorqueSource::EffortTopic, TorqueSource::JointStates] {
                let back = read_training_rows(&path, &BagTopics { velocity, torque, ..BagTopics::default() }, &g).unwrap();
                let want = rows();
                let n = if torque == TorqueSource::JointStates { want.len() - 1 } else { want.len() };
                assert_eq!(back.len(), n, "{velocity:?} {torque:?}");
                for (a, b) in want.iter().zip(&back) {
                    assert_eq!(a.torque, b.torque, "{velocity:?} {torque:?} at {}", a.t);
                    assert!((a.t - b.t).abs() < 1e-12);
                    let tol = if velocity == VelocitySource::Odometry { 0.0 } else { 1e-15 };
                    assert!((a.nu[0] - b.nu[0]).abs() <= tol && (a.nu[1] - b.nu[1]).abs() <= tol, "{:?} vs {:?}", a.nu, b.nu);
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
