//! The active-set QP solver (wmr-core) against clarabel on the same QPs: the QPs of the study
//! scenarios (recorded by `mpc_check`), and random feasible and infeasible ones. The full
//! agreement test (≥ 10⁵ QPs) is ignored in the README's test command and runs in `.ci/run`:
//! `cargo test --release -p wmr-sim --test sim mpc_solvers -- --ignored --nocapture`.
//!
//! **Tolerances** (docs/performance.md): per QP, `max_i |x_i − x_i^clarabel| ≤ 1e-4 (1 +
//! max_i |x_i|)` — clarabel's interior point stops within its own tolerances (gap 1e-8) of a
//! bound the active set meets exactly; the active set's optimality residuals (stationarity,
//! primal and complementary slackness) below 1e-9 in the data's units, every multiplier ≥ 0;
//! its objective at most 1e-7 (relative) above the one clarabel reports (clarabel's duality-gap
//! tolerance is 1e-8; measured up to 1.6e-9 on the random problems). Statuses: both solve every MPC QP;
//! on an infeasible QP the active set says `Infeasible` and clarabel (almost) primal infeasible.

use std::sync::{Arc, Mutex};
use wmr_core::qp::{index_len, real_len, QpStatus};
use wmr_core::rng::SplitMix64;
use wmr_sim::kinds::mpc::{ClarabelQp, HostQp};
use wmr_sim::mpc_check::{record, QpLog, QpRecord, STUDY_SCENARIOS};

/// Tight speed, yaw-rate and rate bounds: active through the transients.
const BOUNDED: &str = "v_max = 0.6\nomega_max = 0.8\na_max = 2.0\nalpha_max = 6.0";

fn recorded(names: &[&str], params: &str) -> Vec<QpRecord> {
    let log: QpLog = Arc::new(Mutex::new(Vec::new()));
    record(&log, names, params).unwrap();
    let v = log.lock().unwrap().clone();
    v
}

/// Checks every record against the tolerances of the module docs; returns (worst relative
/// |Δx|, QPs with an active constraint).
fn check(recs: &[QpRecord], what: &str) -> (f64, usize) {
    let mut worst = 0.0f64;
    let mut with_active = 0;
    for (i, r) in recs.iter().enumerate() {
        assert_eq!(r.active_set, QpStatus::Solved, "{what} QP {i}");
        assert!(matches!(r.clarabel, clarabel::solver::SolverStatus::Solved), "{what} QP {i}: clarabel {:?}", r.clarabel);
        let rel = r.x_diff / (1.0 + r.x_norm);
        assert!(rel <= 1e-4, "{what} QP {i}: |Δx| {:e} (|x| {:e})", r.x_diff, r.x_norm);
        let k = r.kkt;
        assert!(k.stationarity < 1e-9 && k.primal < 1e-9 && k.complementarity < 1e-9 && k.dual == 0.0, "{what} QP {i}: {k:?}");
        assert!(
            r.objective_diff <= 1e-7 * (1.0 + r.objective_diff.abs()),
            "{what} QP {i}: objective above clarabel's by {:e}",
            r.objective_diff
        );
        worst = worst.max(rel);
        with_active += usize::from(r.active > 0);
    }
    (worst, with_active)
}

/// ≥ 10⁵ QPs: the three study scenarios as the study runs the MPC (150 003 QPs) and the study's
/// line with tight bounds (30 001 QPs, bounds active through the transient).
#[test]
#[ignore]
fn study_qps_agree_with_clarabel() {
    let study = recorded(&STUDY_SCENARIOS, "");
    let bounded = recorded(&["study_line"], BOUNDED);
    assert!(study.len() + bounded.len() >= 100_000, "{} QPs", study.len() + bounded.len());
    let (w1, a1) = check(&study, "study");
    let (w2, a2) = check(&bounded, "bounded");
    assert!(a2 > 1000, "only {a2} bounded QPs with an active constraint");
    println!("study: {} QPs ({a1} with an active constraint), worst relative |Δx| {w1:.1e}", study.len());
    println!("bounded line: {} QPs ({a2} with an active constraint), worst relative |Δx| {w2:.1e}", bounded.len());
}

/// The README's share: the built-in line (20 s) with tight bounds, 20 001 QPs.
#[test]
fn line_qps_agree_with_clarabel() {
    let recs = recorded(&["line"], BOUNDED);
    let (worst, active) = check(&recs, "line");
    assert!(active > 500, "only {active} QPs with an active constraint");
    println!("line, bounded: {} QPs ({active} with an active constraint), worst relative |Δx| {worst:.1e}", recs.len());
}

/// A random strictly convex QP of `n` variables and `m` rows (difference rows like the MPC's
/// rate bounds, and dense ones), feasible by construction (bounds around a point x₀), or made
/// infeasible by one row whose lower bound exceeds its largest value over the box.
fn random(rng: &mut SplitMix64, n: usize, m: usize, feasible: bool) -> HostQp {
    let mut qp = HostQp::new(n, m, vec![0.0; real_len(n, m)], vec![0; index_len(n)]).unwrap();
    let d = qp.data_mut();
    let g: Vec<f64> = (0..n * n).map(|_| rng.normal()).collect();
    for i in 0..n {
        for j in 0..=i {
            d.h[i * (i + 1) / 2 + j] = (0..n).map(|k| g[k * n + i] * g[k * n + j]).sum::<f64>() + if i == j { 0.5 } else { 0.0 };
        }
    }
    let x0: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    for (i, x) in x0.iter().enumerate() {
        d.f[i] = 5.0 * rng.normal();
        let w = rng.uniform_in(0.05, 1.0);
        d.lb[i] = if feasible && rng.uniform() < 0.15 { f64::NEG_INFINITY } else { x - w };
        d.ub[i] = if feasible && rng.uniform() < 0.15 { f64::INFINITY } else { x + w };
    }
    for r in 0..m {
        let row = &mut d.a[r * n..(r + 1) * n];
        if r % 2 == 0 && n > 1 {
            let c = r / 2 % (n - 1);
            row[c + 1] = 1.0;
            row[c] = -1.0;
        } else {
            for v in row.iter_mut() {
                *v = if rng.uniform() < 0.6 { rng.normal() } else { 0.0 };
            }
        }
        let v: f64 = row.iter().zip(&x0).map(|(a, x)| a * x).sum();
        let w = rng.uniform_in(0.01, 0.5);
        d.lo[r] = if rng.uniform() < 0.2 { f64::NEG_INFINITY } else { v - w };
        d.hi[r] = if rng.uniform() < 0.2 { f64::INFINITY } else { v + w };
    }
    if !feasible && m > 0 {
        // Row 0's largest value over the box, plus a margin, as its lower bound.
        let r = (rng.next_u64() % m as u64) as usize;
        let row = d.a[r * n..(r + 1) * n].to_vec();
        let top: f64 = row.iter().enumerate().map(|(i, a)| if *a > 0.0 { a * d.ub[i] } else { a * d.lb[i] }).sum();
        d.lo[r] = top + 0.1 + rng.uniform();
        d.hi[r] = f64::INFINITY;
    }
    qp
}

#[test]
fn random_qps_agree_with_clarabel() {
    let mut rng = SplitMix64::for_stream(2026, 12);
    let (mut worst, mut active) = (0.0f64, 0usize);
    for case in 0..2000 {
        let (n, m) = (1 + case % 24, case % 17);
        let mut qp = random(&mut rng, n, m, true);
        assert_eq!(qp.solve(), QpStatus::Solved, "case {case}");
        let x = qp.solution().to_vec();
        let mut c = ClarabelQp::new(&qp, 200).unwrap();
        let out = c.solve();
        assert!(matches!(out.status, clarabel::solver::SolverStatus::Solved), "case {case}: clarabel {:?}", out.status);
        let scale = 1.0 + x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let diff = x.iter().zip(out.x).fold(0.0f64, |a, (p, q)| a.max((p - q).abs())) / scale;
        assert!(diff <= 1e-4, "case {case} (n {n}, m {m}): relative |Δx| {diff:e}");
        assert!(
            qp.objective() <= out.objective + 1e-7 * (1.0 + out.objective.abs()),
            "case {case} (n {n}, m {m}): objective {:e} vs clarabel {:e}, |Δx| {diff:e}, kkt {:?}",
            qp.objective(),
            out.objective,
            qp.kkt()
        );
        worst = worst.max(diff);
        active += qp.active().count();
    }
    assert!(active > 2000, "{active} active constraints over 2000 problems");
    println!("2000 random feasible QPs: worst relative |Δx| {worst:.1e}, {active} active constraints");
}

#[test]
fn random_infeasible_qps_are_infeasible_for_both() {
    let mut rng = SplitMix64::for_stream(2026, 13);
    for case in 0..500 {
        let (n, m) = (1 + case % 20, 1 + case % 9);
        let mut qp = random(&mut rng, n, m, false);
        assert_eq!(qp.solve(), QpStatus::Infeasible, "case {case}");
        let mut c = ClarabelQp::new(&qp, 200).unwrap();
        let status = c.solve().status;
        assert!(
            matches!(status, clarabel::solver::SolverStatus::PrimalInfeasible | clarabel::solver::SolverStatus::AlmostPrimalInfeasible),
            "case {case}: clarabel {status:?}"
        );
    }
}
