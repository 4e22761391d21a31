//! A full closed-loop run per controller: the built-in `line` scenario, 20 s at 1 kHz (20 000
//! ticks), unlogged (`simulate_unlogged`: the simulation alone) and with the streaming metrics
//! fed every row (what a sweep does per run). `cargo bench -p wmr-sim --bench run`; throughput
//! is reported in closed-loop steps/s. The DC-motor group uses the built-in `motors` scenario
//! shortened to 20 s.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;
use wmr_sim::edit::{parse_table, scenario_table, set_value, KeyPath, TomlValue};
use wmr_sim::metrics::MetricsAccumulator;
use wmr_sim::runner::Prepared;

fn prepared(name: &str) -> Prepared {
    let s = wmr_sim::scenario::builtin(name).unwrap().unwrap();
    let mut t = scenario_table(&s).unwrap();
    set_value(&mut t, &KeyPath::parse("simulation.duration").unwrap(), TomlValue::Float(20.0)).unwrap();
    Prepared::new(parse_table(&t, name, &s.base_dir, &s.registry).unwrap()).unwrap()
}

fn full_runs(c: &mut Criterion) {
    for scenario in ["line", "motors"] {
        let p = prepared(scenario);
        assert_eq!(p.setup.ticks, 20_000);
        let mut g = c.benchmark_group(format!("run_20s_1kHz_{scenario}"));
        g.sample_size(10).measurement_time(Duration::from_secs(4)).throughput(Throughput::Elements(p.setup.ticks));
        for (spec, ctrl) in &p.controllers {
            g.bench_function(format!("{}/unlogged", spec.name()), |b| {
                b.iter(|| {
                    let mut c = ctrl.clone();
                    black_box(c.simulate_unlogged(&p.setup))
                })
            });
            if scenario == "line" {
                let settings = p.metrics_settings().with_signals(wmr_core::control::Controller::signals(ctrl));
                let observer = wmr_sim::build::observer(&p.loaded, spec);
                g.bench_function(format!("{}/metrics", spec.name()), |b| {
                    b.iter(|| {
                        let mut c = ctrl.clone();
                        let mut acc = MetricsAccumulator::new(settings);
                        let s = c.simulate(&p.setup, observer, |row| {
                            acc.push(row);
                            Ok::<(), ()>(())
                        });
                        black_box((s, acc.finish()))
                    })
                });
            }
        }
        g.finish();
    }
}

criterion_group!(benches, full_runs);
criterion_main!(benches);
