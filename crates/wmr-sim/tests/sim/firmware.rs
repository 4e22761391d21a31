//! The on-chip closed loop (`wmr_core::closed_loop`) against the simulator, and the firmware
//! example (`firmware/`, run in QEMU) against the host's f32 and f64 runs of the same loop.
//!
//! The firmware test builds and runs `firmware/run.sh` (twelve firmwares: five controllers and
//! the MPC's horizon sweep × two scalar types, about 2 min), so it is `#[ignore]`d in the README's test command and run by
//! `.ci/run` on its own: `cargo test --release -p wmr-sim --test sim firmware -- --ignored`. It
//! needs `qemu-system-arm`, the `thumbv7em-none-eabihf` target and an ARM `size`
//! (`firmware/run.sh` checks them, and exits 2 without them); without them it says so and
//! passes, unless `WMR_REQUIRE_FIRMWARE=1` (CI) makes their absence a failure.

use super::common::{builtin_text, run_text};
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;
use wmr_core::closed_loop::{ClosedLoop, SeedLine};
use wmr_core::control::Controller;
use wmr_core::real::Real;
use wmr_core::reference::PreparedLine;

/// 10 s at 1 kHz, as the firmware runs.
const TICKS: u32 = 10_000;

/// What a 10 s run ends with: final position error, RMS position error (m) and final state.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Outcome {
    e_final: f64,
    e_rms: f64,
    state: [f64; 5],
}

fn run_loop<T: Real, C: Controller<T>>(mut l: ClosedLoop<T, PreparedLine<T>, C>) -> (ClosedLoop<T, PreparedLine<T>, C>, Outcome) {
    for _ in 0..TICKS {
        l.tick().unwrap_or_else(|f| panic!("{f:?}"));
    }
    let o = Outcome { e_final: l.position_error().to_f64(), e_rms: l.rms_position_error().to_f64(), state: l.state().map(T::to_f64) };
    (l, o)
}

/// The host's run of controller `name` (`pd`, `ct`, `nn`, `gt`, `mpc`) in scalar type `T`.
fn host<T: Real>(name: &str) -> Outcome {
    match name {
        "pd" => run_loop(SeedLine::closed_loop::<T, _>(SeedLine::pd())).1,
        "ct" => run_loop(SeedLine::closed_loop::<T, _>(SeedLine::computed_torque())).1,
        "nn" => run_loop(SeedLine::closed_loop::<T, _>(SeedLine::nn())).1,
        "gt" => run_loop(SeedLine::closed_loop::<T, _>(SeedLine::nn_gain_tuning())).1,
        "mpc" => run_loop(SeedLine::closed_loop::<T, _>(SeedLine::mpc())).1,
        _ => unreachable!(),
    }
}

/// The on-chip loop in f64 is the simulator's loop: `wmr run` of the built-in `line` scenario
/// (its set-up is [`SeedLine`]'s) gives the same pose and velocities at every tick, bit for
/// bit, and the same RMS error (the metrics weight each row by T_c, so to rounding). The seed's
/// three controllers are the scenario's defaults; `nn_gain_tuning` and `mpc`, with no
/// `[controller.params]`, are [`SeedLine::nn_gain_tuning`] and [`SeedLine::mpc`] (the MPC's
/// velocity command through the simulator's `velocity_loop` is `WithWheelPd`'s arithmetic).
#[test]
fn on_chip_loop_in_f64_is_the_simulators_line_run() {
    let text = builtin_text("line").replace("duration = 20.0", "duration = 10.0");
    assert!(text.contains("duration = 10.0"), "line.toml's duration changed: update this test");
    let entries = "[[controller]]\nkind = \"kinematic_pd\"\n[[controller]]\nkind = \"computed_torque\"\n[[controller]]\nkind = \"nn\"\n\
                   [[controller]]\nkind = \"nn_gain_tuning\"\n[[controller]]\nkind = \"mpc\"\n";
    let recs = run_text(&format!("{text}\n{entries}"));
    let check = |rec: &wmr_sim::runner::RunRecord, mut l: ClosedLoop<f64, PreparedLine<f64>, Box<dyn Controller>>| {
        assert!(rec.rows.len() as u32 >= TICKS, "{}: {} rows", rec.name, rec.rows.len());
        for (k, row) in rec.rows.iter().take(TICKS as usize).enumerate() {
            let s = l.state();
            assert_eq!(row.t, l.time(), "{}: tick {k}", rec.name);
            assert_eq!([row.pose[0], row.pose[1], row.nu[0], row.nu[1]], [s[0], s[1], s[3], s[4]], "{}: tick {k}", rec.name);
            assert_eq!(wmr_core::wrap_angle(row.pose[2]), wmr_core::wrap_angle(s[2]), "{}: tick {k}", rec.name);
            l.tick().unwrap();
        }
        let rel = (l.rms_position_error() - rec.metrics.pos_rms_m).abs() / rec.metrics.pos_rms_m;
        assert!(rel < 1e-12, "{}: RMS {} m (on chip) vs {} m (simulator)", rec.name, l.rms_position_error(), rec.metrics.pos_rms_m);
    };
    let by = |kind: &str| recs.iter().find(|r| r.kind == kind).unwrap_or_else(|| panic!("no {kind} run"));
    check(by("kinematic_pd"), SeedLine::closed_loop(Box::new(SeedLine::pd()) as Box<dyn Controller>));
    check(by("computed_torque"), SeedLine::closed_loop(Box::new(SeedLine::computed_torque()) as Box<dyn Controller>));
    check(by("nn"), SeedLine::closed_loop(Box::new(SeedLine::nn()) as Box<dyn Controller>));
    check(by("nn_gain_tuning"), SeedLine::closed_loop(Box::new(SeedLine::nn_gain_tuning()) as Box<dyn Controller>));
    check(by("mpc"), SeedLine::closed_loop(Box::new(SeedLine::mpc()) as Box<dyn Controller>));
}

/// The host's replica of one line of `mpc_horizons` (firmware/src/bin/mpc_horizons.rs): the
/// MPC of horizon `n` on the figure-eight for 500 ticks; its RMS position error.
fn host_sweep<T: Real>(n: usize, tight: bool) -> T {
    use wmr_core::control::mpc::{Mpc, MpcConfig};
    use wmr_core::control::pd::{PdGains, WithWheelPd};
    let of = T::of;
    let cfg = if tight {
        MpcConfig { horizon: n, v_max: of(0.6), omega_max: of(0.8), a_max: Some(of(2.0)), ..MpcConfig::default() }
    } else {
        MpcConfig { horizon: n, ..MpcConfig::default() }
    };
    type M<T> = Mpc<T, Vec<T>, Vec<u16>>;
    let m = M::new(cfg, of(SeedLine::CONTROL_PERIOD), vec![T::zero(); M::<T>::real_len(&cfg)], vec![0; M::<T>::index_len(&cfg)]).unwrap();
    let eight = wmr_core::reference::FigureEight { centre: [of(0.0); 2], amplitude: of(2.0), frequency: of(0.2) };
    let start = wmr_core::Pose::new(of(-0.3), of(-0.3), of(0.0));
    let c = WithWheelPd::new(m, PdGains::default(), SeedLine::robot());
    let mut l = ClosedLoop::new(SeedLine::robot(), eight, c, start, wmr_core::nalgebra::Vector2::zeros(), of(SeedLine::CONTROL_PERIOD), 1);
    for _ in 0..500 {
        l.tick().unwrap_or_else(|f| panic!("{f:?}"));
    }
    l.rms_position_error()
}

/// The result lines of `firmware/run.sh`, by (controller, scalar): their `key=value` fields.
fn parse(stdout: &str) -> HashMap<(String, String), HashMap<String, String>> {
    let mut out = HashMap::new();
    for line in stdout.lines().filter(|l| l.starts_with("wmr-firmware ") && l.contains(" status=")) {
        let kv: HashMap<String, String> =
            line.split_whitespace().skip(1).filter_map(|f| f.split_once('=')).map(|(k, v)| (k.to_string(), v.to_string())).collect();
        out.insert((kv["controller"].clone(), kv["scalar"].clone()), kv);
    }
    out
}

fn bits(kv: &HashMap<String, String>, key: &str) -> u64 {
    let v = &kv[key];
    u64::from_str_radix(v.trim_start_matches("0x"), 16).unwrap_or_else(|e| panic!("{key}={v}: {e}"))
}

/// The firmware's tracking error after 10 s of simulated time, in QEMU, against the host's runs
/// of the same loop: f32 firmware within 1e-4 m of the host's f32 and within 1 mm of the host's
/// f64; and, since both sides do the same IEEE operations in the same order, bit for bit equal
/// to the host in the same scalar type (final error, RMS error and final state).
#[test]
#[ignore = "slow (builds twelve firmwares, about 2 min): .ci/run runs it with --ignored"]
fn firmware_in_qemu_matches_the_host() {
    let required = std::env::var("WMR_REQUIRE_FIRMWARE").as_deref() == Ok("1");
    let skip = |why: &str| {
        assert!(!required, "WMR_REQUIRE_FIRMWARE=1 but {why}");
        println!("firmware test skipped: {why}");
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware/run.sh");
    if !script.exists() {
        return skip("no firmware/ next to this crate (a packaged copy of wmr-sim)");
    }
    let out = Command::new("bash").arg(&script).output().expect("bash runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    // run.sh's own check of its tools (QEMU, the target, an ARM `size`): status 2, nothing built.
    if out.status.code() == Some(2) {
        return skip(String::from_utf8_lossy(&out.stderr).trim());
    }
    println!("{stdout}");
    assert!(out.status.success(), "firmware/run.sh failed ({}):\n{stdout}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    let results = parse(&stdout);
    // The horizon sweep: every line there, its RMS error the host's (same scalar) exactly.
    let sweep: Vec<HashMap<&str, &str>> = stdout
        .lines()
        .filter(|l| l.starts_with("wmr-firmware sweep "))
        .map(|l| l.split_whitespace().skip(2).filter_map(|f| f.split_once('=')).collect())
        .collect();
    assert_eq!(sweep.len(), 12 + 4, "sweep lines:\n{stdout}");
    for kv in &sweep {
        let (n, tight): (usize, bool) = (kv["horizon"].parse().unwrap(), kv["bounds"] == "tight");
        let rms = kv["e_pos_rms_m"];
        match kv["scalar"] {
            "f32" => assert_eq!(rms.parse::<f32>().unwrap(), host_sweep::<f32>(n, tight), "sweep f32 {kv:?}"),
            _ => assert_eq!(rms.parse::<f64>().unwrap(), host_sweep::<f64>(n, tight), "sweep f64 {kv:?}"),
        }
    }
    for name in ["pd", "ct", "nn", "gt", "mpc"] {
        let (h32, h64) = (host::<f32>(name), host::<f64>(name));
        for (scalar, h) in [("f32", h32), ("f64", h64)] {
            let fw = results.get(&(name.to_string(), scalar.to_string())).unwrap_or_else(|| panic!("no result line for {name} {scalar}"));
            assert_eq!(fw["status"], "ok", "{name} {scalar}");
            assert_eq!(fw["ticks"], TICKS.to_string(), "{name} {scalar}");
            let e: f64 = fw["e_pos_final_m"].parse().unwrap();
            let to_f64 = |b: u64| if scalar == "f32" { f64::from(f32::from_bits(b as u32)) } else { f64::from_bits(b) };
            let (e_bits, rms_bits) = (to_f64(bits(fw, "e_pos_final_bits")), to_f64(bits(fw, "e_pos_rms_bits")));
            assert!((e - e_bits).abs() <= 1e-6 * e.abs().max(1e-12), "{name} {scalar}: printed {e} vs bits {e_bits}");
            if scalar == "f32" {
                assert!((e_bits - h32.e_final).abs() < 1e-4, "{name}: firmware f32 {e_bits} m vs host f32 {} m", h32.e_final);
                assert!((e_bits - h64.e_final).abs() < 1e-3, "{name}: firmware f32 {e_bits} m vs host f64 {} m", h64.e_final);
            }
            assert_eq!((e_bits, rms_bits), (h.e_final, h.e_rms), "{name} {scalar}: firmware vs host, same scalar type");
            println!(
                "{name} {scalar}: e_final {e_bits:.6e} m (host f32 {:.6e}, f64 {:.6e}), RMS {rms_bits:.9} m, step {} insns (mean)",
                h32.e_final, h64.e_final, fw["step_insns_mean"]
            );
        }
    }
}
