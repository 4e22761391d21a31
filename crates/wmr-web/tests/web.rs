//! The playground's JSON interface, natively: the settings are the scenario edits they say, a
//! run is `wmr run`'s, and bad input gets a message, never a panic.

use serde_json::{json, Value};
use wmr_sim::runner::{Prepared, RunEntry, RunOptions};
use wmr_web::{apply, handle, load, Payload, Settings, Source};

fn call(request: Value) -> Value {
    serde_json::from_str(&handle(&request.to_string())).expect("every reply is JSON")
}

fn builtin(name: &str) -> Source {
    Source { builtin: Some(name.into()), ..Source::default() }
}

#[test]
fn a_run_is_the_runner_s_number_for_number() {
    // The same scenario run by wmr_sim::runner directly (what `wmr run` does): the same summary.
    let loaded = wmr_sim::scenario::builtin("line").unwrap().unwrap();
    let p = Prepared::new(loaded).unwrap();
    let expected: Vec<Value> = (0..p.controllers.len())
        .map(|i| serde_json::to_value(RunEntry::of(&p.run_with_progress(i, &RunOptions::default(), &|_| {}).unwrap())).unwrap())
        .collect();
    let reply = call(json!({"op": "run", "builtin": "line"}));
    assert_eq!(reply["ok"], true, "{reply}");
    let runs = reply["runs"].as_array().unwrap();
    assert_eq!(runs.len(), expected.len());
    for (r, e) in runs.iter().zip(&expected) {
        for k in ["name", "kind", "status", "message", "metrics"] {
            assert_eq!(r[k], e[k], "{k}");
        }
        assert_eq!(r["plant_steps"], 20_000, "20 s at 1 ms");
        let kept = r["series"]["t"].as_array().unwrap().len();
        assert!(kept <= wmr_web::DEFAULT_KEEP && kept > wmr_web::DEFAULT_KEEP / 2, "{kept} points");
    }
}

#[test]
fn the_exported_scenario_runs_to_the_same_numbers() {
    let settings = Settings { payload: Some(Payload { mass: 3.0, offset: -0.1 }), coulomb: Some(0.2), ..Settings::default() };
    let request = json!({"op": "run", "builtin": "study_line", "settings": {"controllers": ["computed_torque", "nn"], "payload": {"mass": 3.0, "offset": -0.1}, "coulomb": 0.2}});
    let reply = call(request);
    assert_eq!(reply["ok"], true, "{reply}");
    let text = reply["scenario"].as_str().unwrap();
    let again = call(json!({"op": "run", "toml": text}));
    assert_eq!(again["runs"].as_array().unwrap().len(), 2);
    for (a, b) in reply["runs"].as_array().unwrap().iter().zip(again["runs"].as_array().unwrap()) {
        assert_eq!(a["metrics"], b["metrics"]);
    }
    // And the table the settings made is the one the file holds.
    let loaded = load(&builtin("study_line")).unwrap();
    let mut s = settings;
    s.controllers = Some(vec!["computed_torque".into(), "nn".into()]);
    assert_eq!(apply(&loaded, &s).unwrap(), toml::from_str::<toml::Table>(text).unwrap());
}

#[test]
fn a_payload_is_a_point_mass_by_the_parallel_axis_theorem() {
    // study_line's true robot is the bare platform (17 kg, C at 0.05 m, 0.537 kg m²) with 8 kg at
    // 0.14 m (its comment); the same payload added to `line`'s bare platform gives it.
    let loaded = load(&builtin("line")).unwrap();
    let t = apply(&loaded, &Settings { payload: Some(Payload { mass: 8.0, offset: 0.14 }), ..Settings::default() }).unwrap();
    let robot = &t["robot"];
    assert_eq!(robot["platform_mass"].as_float(), Some(25.0));
    assert!((robot["com_offset"].as_float().unwrap() - 0.0788).abs() < 1e-12);
    assert!((robot["platform_inertia"].as_float().unwrap() - 0.5811).abs() < 1e-4, "{}", robot["platform_inertia"]);
    // The model is the controllers' belief: untouched.
    assert_eq!(t.get("model"), toml::Table::try_from(&loaded.scenario).unwrap().get("model"));
    // Zero mass changes nothing.
    let same = apply(&loaded, &Settings { payload: Some(Payload { mass: 0.0, offset: 0.3 }), ..Settings::default() }).unwrap();
    assert_eq!(same["robot"], apply(&loaded, &Settings::default()).unwrap()["robot"]);
}

#[test]
fn switches_remove_disturbances_and_freeze_learning() {
    let reply = call(
        json!({"op": "run", "builtin": "study_disturbed", "settings": {"controllers": ["nn"], "disturbances": false, "learning": false}}),
    );
    assert_eq!(reply["ok"], true, "{reply}");
    let file: toml::Table = toml::from_str(reply["scenario"].as_str().unwrap()).unwrap();
    assert!(file.get("disturbance").is_none());
    let nn = &file["controller"].as_array().unwrap()[0]["gains"];
    assert_eq!((nn["f"].as_float(), nn["g"].as_float()), (Some(0.0), Some(0.0)));
    let w: Vec<f64> = reply["runs"][0]["series"]["w_norm"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(w.iter().all(|&x| x == w[0]), "‖Ŵ‖ frozen");
    // With learning on, the weights move.
    let on =
        call(json!({"op": "run", "builtin": "study_disturbed", "settings": {"controllers": ["nn"], "disturbances": false}, "keep": 50}));
    let w: Vec<f64> = on["runs"][0]["series"]["w_norm"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(w.iter().any(|&x| x != w[0]));
}

#[test]
fn a_gain_edit_reaches_the_controller() {
    let base = call(json!({"op": "run", "builtin": "line", "settings": {"controllers": ["computed_torque"]}}));
    let edit = call(
        json!({"op": "run", "builtin": "line", "settings": {"controllers": ["computed_torque"], "gains": [{"controller": "computed_torque", "key": "kinematic.ky", "value": "4.0"}]}}),
    );
    assert_eq!(edit["ok"], true, "{edit}");
    assert!(edit["scenario"].as_str().unwrap().contains("ky = 4.0"));
    assert_ne!(base["runs"][0]["metrics"]["pos_rms_m"], edit["runs"][0]["metrics"]["pos_rms_m"]);
}

#[test]
fn bad_input_gets_a_message() {
    let cases = [
        (
            json!({"op": "run", "toml": "name = \"x\"\n[simulation]\nduraton = 3.0\n"}),
            "scenario.toml:3:1: key `simulation.duraton`: expected a known key",
        ),
        (json!({"op": "run", "builtin": "nope"}), "nope: expected the name of a built-in scenario: one of `line`"),
        (json!({"op": "run", "builtin": "line", "settings": {"controllers": ["pid"]}}), "`pid` is not a controller of the scenario"),
        (json!({"op": "run", "builtin": "line", "settings": {"controllers": []}}), "expected at least one controller"),
        (
            json!({"op": "run", "builtin": "line", "settings": {"payload": {"mass": -1.0, "offset": 0.0}}}),
            "setting `payload.mass` = -1: expected a number ≥ 0",
        ),
        (
            json!({"op": "run", "builtin": "line", "settings": {"gains": [{"controller": "nn", "key": "gains.f", "value": "fast"}]}}),
            "expected a number or an array of numbers",
        ),
        (
            json!({"op": "run", "builtin": "line", "settings": {"gains": [{"controller": "nn", "key": "gains.f", "value": "-1.0"}]}}),
            "controller[2].gains.f",
        ),
        (json!({"op": "run", "builtin": "line", "settings": {"viscous": "much"}}), "the request is not a valid request object"),
        (json!({"op": "run", "builtin": "line", "keep": 1}), "`keep` = 1: expected 2 to 20000"),
        (json!({"op": "fly"}), "unknown operation `fly`"),
        (json!({"op": "run"}), "the request names no scenario"),
        (
            json!({"op": "run", "toml": "name = \"w\"\n[[controller]]\nkind = \"nn\"\n[controller.network]\nweights = \"trained\"\n"}),
            "cannot read weight files",
        ),
        (
            json!({"op": "run", "toml": "name = \"q\"\n[[controller]]\nkind = \"mpc\"\n[controller.params]\nsolver = \"clarabel\"\n"}),
            "no clarabel",
        ),
    ];
    for (request, expected) in cases {
        let reply = call(request.clone());
        // The native build of this crate has clarabel only if another member turned it on.
        if expected == "no clarabel" && reply["ok"] == true {
            continue;
        }
        assert_eq!(reply["ok"], false, "{request}: {reply}");
        let e = reply["error"].as_str().unwrap();
        assert!(e.contains(expected), "{request}:\n  {e}\n  expected to contain: {expected}");
    }
    for junk in ["", "not json", "[]", "{\"op\": 3}", "{\"op\": \"run\", \"extra\": 1}"] {
        let reply: Value = serde_json::from_str(&handle(junk)).unwrap();
        assert_eq!(reply["ok"], false, "{junk}");
    }
}

#[test]
fn a_diverged_run_says_when_and_in_which_state() {
    // A speed bound below the reference's 0.5 m/s: the run must stop, and say so.
    let text = "name = \"slow\"\n[simulation]\nmax_speed = 0.2\n[[controller]]\nkind = \"computed_torque\"\n";
    let reply = call(json!({"op": "run", "toml": text}));
    assert_eq!(reply["ok"], true, "{reply}");
    let r = &reply["runs"][0];
    assert_eq!(r["status"], "diverged");
    let m = r["message"].as_str().unwrap();
    assert!(m.starts_with("diverged at t = ") && m.contains("exceeds simulation.max_speed = 0.2 m/s"), "{m}");
    let logged = r["metrics"]["logged_time_s"].as_f64().unwrap();
    assert!(logged > 0.0 && logged < 20.0, "{logged}");
    assert_eq!(r["plant_steps"].as_f64().unwrap(), (logged / 0.001).round());
}

#[test]
fn describe_lists_what_the_controls_edit() {
    let d = call(json!({"op": "describe", "builtin": "study_disturbed"}));
    assert_eq!(d["disturbances"], 5);
    assert_eq!(d["robot"]["viscous"], 0.04);
    let names: Vec<&str> = d["controllers"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(&names[..3], ["kinematic_pd", "computed_torque", "nn"]);
    let ct = &d["controllers"][1]["gains"];
    assert!(ct.as_array().unwrap().iter().any(|g| g["key"] == "gains.k4" && g["array"] == true && g["value"] == json!([10.0, 10.0])));
    let b = call(json!({"op": "builtins"}));
    assert_eq!(b["builtins"].as_array().unwrap().len(), wmr_sim::scenario::BUILTIN.len());
}
