//! Closed-loop behaviour of every controller on the paper's scenario (offline, in-process).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use slidewire::sim::offline::LoopSample;
use slidewire::sim::scenario::Scenario;
use slidewire::sim::studies::{RunReport, RunResult, RunSpec, paper_studies, run_all, run_offline};
use slidewire_controller::{ControllerKind, ParamSet};

fn run(kind: ControllerKind, saturation: Option<f64>) -> (RunReport, Vec<LoopSample>) {
    let mut trace = Vec::new();
    let report = run_offline(
        &RunSpec::new(kind.law(), saturation),
        &Scenario::paper(),
        &ParamSet::defaults(),
        0,
        &mut |s| trace.push(*s),
    )
    .unwrap();
    (report, trace)
}

#[test]
fn every_controller_tracks_the_reference_under_the_disturbance() {
    for (spec, RunResult { report, trace }) in paper_studies()
        .iter()
        .zip(run_all(&paper_studies(), &Scenario::paper(), &ParamSet::defaults(), true).unwrap())
    {
        assert_eq!(trace.len(), 10_000, "{}", spec.name);
        assert!(
            trace.iter().all(|s| s.x.q.iter().chain(s.tau_cmd_nm.iter()).all(|v| v.is_finite())),
            "{}: non-finite state or torque",
            spec.name
        );
        let last = trace.last().unwrap();
        let e_final = last.control.e.abs().max();
        assert!(e_final < 1e-3, "{}: final |e| = {e_final}", spec.name);
        // Tracking holds over the whole last second, not only at the last sample.
        let late = trace.iter().filter(|s| s.t_s >= 9.0).map(|s| s.control.e.abs().max());
        assert!(late.fold(0.0, f64::max) < 1e-3, "{}: |e| ≥ 1e-3 rad after 9 s", spec.name);
        assert!(report.settling_time.iter().all(Option::is_some), "{}: not settled", spec.name);
    }
}

#[test]
fn the_proposed_controllers_settle_within_the_fixed_time_bound() {
    let runs = [
        (ControllerKind::Nfsmc, None),
        (ControllerKind::Anfsmc, None),
        (ControllerKind::Anfsmc, Some(50.0)),
        (ControllerKind::AnfsmcAs, Some(50.0)),
    ];
    for (kind, sat) in runs {
        let (report, _) = run(kind, sat);
        let bound = report.fixed_time_bounds.unwrap().t_max_s;
        for (j, t) in report.settling_time.iter().enumerate() {
            let t = t.unwrap_or(f64::INFINITY);
            assert!(
                t <= bound,
                "{}: joint {} settles at {t} s > T_r + T_s = {bound} s",
                report.name,
                j + 1
            );
        }
    }
}

#[test]
fn anfsmc_estimates_are_non_decreasing_and_end_finite() {
    let (report, trace) = run(ControllerKind::Anfsmc, None);
    let b: Vec<[f64; 3]> = trace.iter().map(|s| s.control.b_hat.unwrap()).collect();
    assert_eq!(b[0], [0.0; 3], "b̂(0) = 0 (Section 4.2)");
    for w in b.windows(2) {
        for i in 0..3 {
            assert!(w[1][i] >= w[0][i], "b̂{i} decreased: {} → {}", w[0][i], w[1][i]);
        }
    }
    let last = report.final_b_hat.unwrap();
    assert!(last.iter().all(|x| x.is_finite() && *x > 0.0), "{last:?}");
    // They converge: the last second adds less than 1 % of the final value.
    let at_9s = trace[9000].control.b_hat.unwrap();
    for i in 0..3 {
        assert!(
            (last[i] - at_9s[i]) < 0.01 * last[i],
            "b̂{i} still growing: {} → {}",
            at_9s[i],
            last[i]
        );
    }
}

#[test]
fn anfsmc_as_keeps_zeta_finite_and_the_applied_torque_within_the_limit() {
    let (report, trace) = run(ControllerKind::AnfsmcAs, Some(50.0));
    // The command does saturate at the start (the case the compensator is for) …
    assert!(trace.iter().any(|s| s.tau_cmd_nm.abs().max() > 500.0));
    for s in &trace {
        let zeta = s.control.zeta.unwrap();
        assert!(zeta.iter().all(|z| z.is_finite()), "ζ non-finite at k = {}", s.k);
        assert!(zeta.norm() <= 0.006 * 2f64.sqrt() + 1e-12, "‖ζ‖ grew at k = {}", s.k);
        assert!(
            s.tau_applied_nm.abs().max() <= 50.0,
            "applied torque over the limit at k = {}",
            s.k
        );
    }
    assert!(report.max_abs_tau.iter().all(|t| *t <= 50.0));
    assert!(report.final_zeta.unwrap().iter().all(|z| z.is_finite()));
}

#[test]
fn runs_are_deterministic_to_the_bit() {
    let (a_report, a) = run(ControllerKind::AnfsmcAs, Some(50.0));
    let (b_report, b) = run(ControllerKind::AnfsmcAs, Some(50.0));
    assert_eq!(a, b);
    assert_eq!(a_report, b_report);
}

#[test]
fn saturation_slows_anfsmc_down() {
    let (free, _) = run(ControllerKind::Anfsmc, None);
    let (sat, _) = run(ControllerKind::Anfsmc, Some(50.0));
    assert!(sat.iae[0] > free.iae[0] && sat.settling_time[0] > free.settling_time[0]);
}

fn torques(scenario: &Scenario, kind: ControllerKind, saturation: Option<f64>) -> Vec<[u64; 2]> {
    let mut out = Vec::new();
    run_offline(
        &RunSpec::new(kind.law(), saturation),
        scenario,
        &ParamSet::defaults(),
        0,
        &mut |s| out.push([s.tau_applied_nm[0].to_bits(), s.tau_applied_nm[1].to_bits()]),
    )
    .unwrap();
    out
}

#[test]
fn the_paper_scenario_through_its_file_is_the_default_run_bit_for_bit() {
    let text = Scenario::paper().to_toml_string();
    let read = Scenario::from_toml_str(&text).unwrap();
    for (kind, saturation) in
        [(ControllerKind::Anfsmc, None), (ControllerKind::AnfsmcAs, Some(50.0))]
    {
        assert_eq!(
            torques(&read, kind, saturation),
            torques(&Scenario::paper(), kind, saturation),
            "{kind:?}"
        );
    }
}

#[test]
fn eq85_sampled_into_a_csv_reference_is_eq85_bit_for_bit() {
    // Row k of the CSV is eq. (85) at t_k, written in round-trip form: the run must not see
    // the difference.
    use slidewire_controller::Reference;
    use slidewire_controller::reference::CsvReference;
    let paper = Scenario::paper();
    let t = paper.plant.control_period_s;
    let rows = (0..paper.samples())
        .map(|k| {
            let r = Reference::PAPER.sample(k as f64 * t);
            [r.q[0], r.q[1], r.qdot[0], r.qdot[1], r.qddot[0], r.qddot[1]]
        })
        .collect();
    let table = CsvReference::new(t, rows).unwrap();
    let inline = CsvReference::parse(&table.to_csv(), t).unwrap();
    let csv = Scenario { reference: Reference::Csv(std::sync::Arc::new(inline)), ..paper.clone() };
    csv.validate().unwrap();
    let again = Scenario::from_toml_str(&csv.to_toml_string()).unwrap();
    assert_eq!(
        torques(&again, ControllerKind::Anfsmc, None),
        torques(&paper, ControllerKind::Anfsmc, None)
    );
    // One row short of the run is refused by name.
    let short = Scenario { duration_s: paper.duration_s + t, ..csv };
    let err = short.validate().unwrap_err().to_string();
    assert!(err.contains("reference") && err.contains("10000 rows, the run 10001"), "{err}");
}

/// The controller's motion check ([`check_motion`]) refuses no state of a real run: every law,
/// ideal actuators and ±50 N·m, the paper's scenario (the largest acceleration is printed: the
/// bound's margin).
///
/// [`check_motion`]: slidewire_protocol::plausible::check_motion
#[test]
fn no_state_of_a_real_run_moves_impossibly() {
    use slidewire_protocol::plausible::{MAX_ABS_QDDOT_RAD_S2, check_motion};
    let mut largest: f64 = 0.0;
    for kind in ControllerKind::ALL {
        for saturation in [None, Some(50.0)] {
            let (_, trace) = run(kind, saturation);
            for w in trace.windows(2) {
                let (a, b) = (&w[0].x, &w[1].x);
                let dt = w[1].t_s - w[0].t_s;
                let (qa, va, qb, vb) = (a.q.into(), a.qdot.into(), b.q.into(), b.qdot.into());
                check_motion((qa, va), (qb, vb), dt)
                    .unwrap_or_else(|e| panic!("{kind:?} {saturation:?} k = {}: {e}", w[1].k));
                largest = largest.max(((b.qdot - a.qdot) / dt).abs().max());
            }
        }
    }
    println!(
        "largest |Δq̇|/Δt of any law's run: {largest:.0} rad/s² (bound {MAX_ABS_QDDOT_RAD_S2:e})"
    );
    assert!(largest < MAX_ABS_QDDOT_RAD_S2 / 10.0, "{largest}");
}
