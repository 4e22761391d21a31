//! The nodes over real DDS, each test inside a network namespace it creates itself
//! (`unshare --net --mount`: only `lo`, up, with multicast and a 224.0.0.0/4 route), so that
//! discovery's multicast and every packet stay on the namespace's loopback; each test checks
//! that `lo` is the only interface and that its packet counter moved. Every test is bounded in
//! time (the child is killed past its limit) and stops by itself.
//!
//! Not as root, the namespace is created inside a user namespace (`--map-root-user`). Without
//! the rights to create either (no unprivileged user namespaces) or without Python's
//! `cyclonedds`, the tests say so and pass, unless `WMR_REQUIRE_NETNS=1` or
//! `WMR_REQUIRE_CYCLONEDDS=1` (CI sets both) make that a failure.

mod closed_loop;
mod cyclone;
mod faults;
mod hostile;
mod stale;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use wmr_ros2::msg;
use wmr_ros2::node::{reliable, Pub, RosNode};

/// Inside the namespace: the body. Outside: re-runs this test alone in a new namespace.
pub fn in_netns(test: &str, limit: Duration, body: impl FnOnce()) {
    netns(test, limit, true, body)
}

/// [`in_netns`] for a test whose nodes must stop before they talk (bad options): nothing is
/// expected on `lo`, and whatever a faulty node would send stays in the namespace.
pub fn in_netns_without_dds(test: &str, limit: Duration, body: impl FnOnce()) {
    netns(test, limit, false, body)
}

fn netns(test: &str, limit: Duration, traffic: bool, body: impl FnOnce()) {
    if std::env::var_os("WMR_IN_NETNS").is_some() {
        let ifaces: Vec<String> =
            std::fs::read_dir("/sys/class/net").unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        assert_eq!(ifaces, ["lo"], "the namespace has other interfaces");
        let before = lo_tx_packets();
        body();
        let after = lo_tx_packets();
        if traffic {
            assert!(after > before, "no packets on lo: the test did not talk over DDS");
        }
        eprintln!("lo: {} packets sent during the test, and no other interface exists", after - before);
        return;
    }
    let script = "mount -t sysfs none /sys && ip link set lo up && ip link set lo multicast on \
                  && ip route add 224.0.0.0/4 dev lo && exec \"$@\"";
    let exe = std::env::current_exe().unwrap();
    // Not root: a user namespace too, where the kernel allows unprivileged ones.
    let root = Command::new("id").arg("-u").output().is_ok_and(|o| o.stdout.trim_ascii() == b"0");
    let userns: &[&str] = if root { &[] } else { &["--map-root-user"] };
    let child = Command::new("unshare")
        .args(userns)
        .args(["--net", "--mount", "sh", "-c", script, "sh"])
        .arg(&exe)
        .args(["--exact", test, "--nocapture", "--test-threads=1"])
        .env("WMR_IN_NETNS", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn();
    let child = match child {
        Ok(c) => c,
        Err(e) => return skip_or_fail("WMR_REQUIRE_NETNS", &format!("cannot run unshare: {e}")),
    };
    let out = wait_limited(child, limit);
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if !out.status.success() && text.contains("unshare failed") {
        return skip_or_fail("WMR_REQUIRE_NETNS", &format!("no network namespace: {text}"));
    }
    eprintln!("{text}");
    assert!(out.status.success(), "{test} failed in its namespace");
    assert!(text.contains("1 passed"), "{test}: the namespace ran no test (wrong name?)");
}

fn lo_tx_packets() -> u64 {
    std::fs::read_to_string("/sys/class/net/lo/statistics/tx_packets").unwrap().trim().parse().unwrap()
}

/// Skips (a note on stderr) unless `var` is set, then fails.
pub fn skip_or_fail(var: &str, why: &str) {
    if std::env::var_os(var).is_some() {
        panic!("{why} ({var} is set)");
    }
    eprintln!("skipped: {why} (set {var}=1 to make this a failure)");
}

/// Waits for a child at most `limit`, killing it past that (and failing).
pub fn wait_limited(mut child: Child, limit: Duration) -> std::process::Output {
    let end = Instant::now() + limit;
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if Instant::now() > end {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!("timed out after {limit:?}:\n{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A node process of the test, killed if the test ends before it.
pub struct NodeProcess(Option<Child>);

impl NodeProcess {
    /// Starts `wmr-ros2 ARGS` in `dir`.
    pub fn start(dir: &Path, args: &[&str]) -> Self {
        let c = Command::new(env!("CARGO_BIN_EXE_wmr-ros2"))
            .args(args)
            .current_dir(dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        Self(Some(c))
    }

    /// Sends SIGINT.
    pub fn interrupt(&self) {
        let pid = self.0.as_ref().unwrap().id().to_string();
        assert!(Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    }

    /// Whether it has exited (its output is then read by [`NodeProcess::finish`]).
    pub fn exited(&mut self) -> bool {
        self.0.as_mut().unwrap().try_wait().unwrap().is_some()
    }

    /// Waits at most `limit` for it to exit.
    pub fn finish(mut self, limit: Duration) -> std::process::Output {
        wait_limited(self.0.take().unwrap(), limit)
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A fresh folder under cargo's target tmp, removed when the test passes.
pub struct TestDir(PathBuf);

impl TestDir {
    /// A new empty folder.
    pub fn new(name: &str) -> Self {
        let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("dds-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Self(d)
    }
}

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Waits at most `limit` for `ok`, failing with `what` past it.
pub fn wait_for(what: &str, limit: Duration, mut ok: impl FnMut() -> bool) {
    let end = Instant::now() + limit;
    while !ok() {
        assert!(Instant::now() < end, "{what} within {limit:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The robot's publishers of a test node: odometry, joint states and `/clock` on their
/// default topics (ROS 2's default QoS).
pub struct RobotTopics {
    /// `/odom`.
    pub odom: Pub<msg::Odometry>,
    /// `/joint_states`.
    pub joints: Pub<msg::JointState>,
    /// `/clock`.
    pub clock: Pub<msg::Clock>,
}

impl RobotTopics {
    /// The publishers on `node`.
    pub fn new(node: &mut RosNode) -> Self {
        Self {
            odom: node.publisher("/odom", reliable(10)).unwrap(),
            joints: node.publisher("/joint_states", reliable(10)).unwrap(),
            clock: node.publisher("/clock", reliable(10)).unwrap(),
        }
    }
}

/// stderr of a finished node, for messages.
pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
