//! Plant and controller as agents with their own Zenoh sessions on loopback (in one process):
//! lockstep equivalence with the offline loop, injected delays, rejected garbage.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use common::pair::{configs, pair};
use slidewire::harness::pair::{PairOutcome, start_pair};
use slidewire::sim::scenario::Scenario;
use slidewire::sim::studies::{RunSpec, run_offline};
use slidewire_controller::{ControllerKind, ParamSet};
use slidewire_plant::Vec2;
use slidewire_protocol::inject::{LinkSpec, Span};
use slidewire_protocol::session::{LoopWait, SessionOptions};
use slidewire_protocol::{Command, LoopMode, PROTOCOL_VERSION, PlantTelemetry, decode, encode};

fn offline_torques(
    kind: ControllerKind,
    scenario: &Scenario,
    saturation: Option<f64>,
    delay: usize,
) -> Vec<Vec2> {
    let mut out = Vec::new();
    run_offline(
        &RunSpec::new(kind.law(), saturation),
        scenario,
        &ParamSet::defaults(),
        delay,
        &mut |s| out.push(s.tau_applied_nm),
    )
    .unwrap();
    out
}

fn networked_torques(outcome: &PairOutcome) -> Vec<Vec2> {
    outcome.plant.records.iter().map(|r| r.tau_applied_nm).collect()
}

fn assert_bit_identical(a: &[Vec2], b: &[Vec2], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: sample counts differ");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            x[0].to_bits() == y[0].to_bits() && x[1].to_bits() == y[1].to_bits(),
            "{what}: torque differs at k = {k}: {x:?} vs {y:?}"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lockstep_over_zenoh_is_bit_identical_to_offline() {
    for (kind, saturation) in
        [(ControllerKind::Anfsmc, None), (ControllerKind::AnfsmcAs, Some(50.0))]
    {
        let scenario = Scenario::paper().with_saturation(saturation);
        let (plant, controller) = configs("bitexact", kind, &scenario, LoopMode::Lockstep);
        let outcome = pair(plant, controller).await;
        assert_eq!(outcome.plant.network.timeouts, 0);
        assert_eq!(outcome.plant.network.messages_rejected, 0);
        assert_eq!(outcome.controller.steps, 10_000);
        let offline = offline_torques(kind, &scenario, saturation, 0);
        assert_bit_identical(&networked_torques(&outcome), &offline, kind.as_str());
        // And so the metrics are exactly the offline ones.
        let networked = slidewire::harness::sink::metrics_of(&outcome.plant.records, &scenario);
        let mut offline_report = None;
        let _ = run_offline(
            &RunSpec::new(kind.law(), saturation),
            &scenario,
            &ParamSet::defaults(),
            0,
            &mut |_| {},
        )
        .map(|r| offline_report = Some(r));
        let offline_report = offline_report.unwrap();
        assert_eq!(networked.iae, offline_report.iae);
        assert_eq!(networked.eci, offline_report.eci);
        assert_eq!(networked.aice, offline_report.aice);
        assert_eq!(networked.settling_time, offline_report.settling_time);
        // The delay was measured on every loop.
        assert_eq!(outcome.plant.network.rtt_us.count, 10_000);
        assert!(outcome.plant.network.rtt_us.p50_us > 0.0);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lockstep_with_an_injected_delay_equals_the_offline_delayed_loop() {
    // FNTSMC: its tracking degrades monotonically with the delay. (ANFSMC's IAE does not: the
    // zero safe torque of the first d samples lets gravity pull joint 1 towards the reference,
    // and the delay damps its sign chattering; see docs/REPRODUCTION.md. ANFTSMC diverges from
    // 3 samples on.)
    let scenario = Scenario::paper().with_duration(4.0);
    let kind = ControllerKind::Fntsmc;
    let mut iae = Vec::new();
    for d in [0u64, 1, 2, 5] {
        let (mut plant, controller) = configs("delay", kind, &scenario, LoopMode::Lockstep);
        plant.inject_in = LinkSpec { delay: Span::Samples(d), ..LinkSpec::default() };
        let outcome = pair(plant, controller).await;
        let offline = offline_torques(kind, &scenario, None, d as usize);
        assert_bit_identical(&networked_torques(&outcome), &offline, &format!("d = {d}"));
        let metrics = slidewire::harness::sink::metrics_of(&outcome.plant.records, &scenario);
        iae.push(metrics.iae[0] + metrics.iae[1]);
    }
    assert!(
        iae.windows(2).all(|w| w[1] >= w[0]),
        "IAE should not decrease with the delay: {iae:?}"
    );
    assert!(iae[3] > iae[0], "a 5-sample delay should degrade tracking: {iae:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_delay_anywhere_on_the_loop_is_the_same_delay() {
    // Two samples injected at each of the four points (plant in/out, controller in/out), or
    // split 1 + 1 between the agents, all equal the offline loop delayed by two samples.
    let scenario = Scenario::paper().with_duration(2.0);
    let kind = ControllerKind::AnfsmcAs;
    let offline = offline_torques(kind, &scenario, None, 2);
    let two = LinkSpec { delay: Span::Samples(2), ..LinkSpec::default() };
    let one = LinkSpec { delay: Span::Time(Duration::from_millis(1)), ..LinkSpec::default() };
    for place in ["plant-in", "plant-out", "controller-in", "controller-out", "split"] {
        let (mut plant, mut controller) = configs("placement", kind, &scenario, LoopMode::Lockstep);
        match place {
            "plant-in" => plant.inject_in = two,
            "plant-out" => plant.inject_out = two,
            "controller-in" => controller.inject_in = two,
            "controller-out" => controller.inject_out = two,
            _ => {
                plant.inject_out = one;
                controller.inject_out = one;
            }
        }
        let outcome = pair(plant, controller).await;
        assert_bit_identical(&networked_torques(&outcome), &offline, place);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_way_of_waiting_runs_the_same_lockstep_loop() {
    // `--wait` changes who runs the loop (a thread of the agent's own, spinning, parking or
    // both, or zenoh's callback, with a thread spinning beside it or not) and never what it
    // computes: the same torques, with and
    // without delay, and nothing dropped on the way.
    let scenario = Scenario::paper().with_duration(2.0).with_saturation(Some(50.0));
    let kind = ControllerKind::AnfsmcAs;
    let pairs = [
        (LoopWait::CallbackSpin, LoopWait::Callback),
        (LoopWait::CallbackSpin, LoopWait::CallbackSpin),
        (LoopWait::Adaptive, LoopWait::Callback),
        (LoopWait::Adaptive, LoopWait::Adaptive),
        (LoopWait::Spin, LoopWait::Callback),
        (LoopWait::Park, LoopWait::Park),
        (LoopWait::Callback, LoopWait::Callback),
        (LoopWait::Callback, LoopWait::Spin),
    ];
    for (plant_wait, controller_wait) in pairs {
        for d in [0u64, 2] {
            let (mut plant, mut controller) = configs("wait", kind, &scenario, LoopMode::Lockstep);
            plant.lockstep_wait = plant_wait;
            controller.wait = controller_wait;
            plant.inject_in = LinkSpec { delay: Span::Samples(d), ..LinkSpec::default() };
            let outcome = pair(plant, controller).await;
            let place = format!("plant {plant_wait:?}, controller {controller_wait:?}, d = {d}");
            assert_eq!(outcome.plant.network.timeouts, 0, "{place}");
            assert_eq!(outcome.plant.network.command_queue_drops, 0, "{place}");
            assert_eq!(outcome.controller.state_queue_drops, 0, "{place}");
            assert_eq!(outcome.plant.network.telemetry.dropped, 0, "{place}");
            assert_eq!(outcome.plant.network.telemetry.published, 2_000, "{place}");
            assert_eq!(outcome.plant.records.len(), 2_000, "{place}");
            let offline = offline_torques(kind, &scenario, Some(50.0), d as usize);
            assert_bit_identical(&networked_torques(&outcome), &offline, &place);
        }
    }
}

/// The next plant telemetry message (bounded wait).
async fn next(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
) -> PlantTelemetry {
    let s = tokio::time::timeout(Duration::from_secs(30), sub.recv_async())
        .await
        .expect("no plant telemetry")
        .unwrap();
    decode::<PlantTelemetry>(&s.payload().to_bytes()).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_and_foreign_commands_are_rejected_counted_and_the_loop_goes_on() {
    let scenario = Scenario::paper().with_duration(1000.0);
    let kind = ControllerKind::Anfsmc;
    let (plant_cfg, controller_cfg) = configs("garbage", kind, &scenario, LoopMode::Lockstep);
    let keys = plant_cfg.keys.clone();
    let stop = Arc::new(AtomicBool::new(false));
    let handle = start_pair(plant_cfg, controller_cfg, stop.clone()).await.unwrap();

    // A saboteur with its own session, connected to the plant.
    let saboteur = slidewire::harness::session::open_session(&SessionOptions::connecting(
        handle.plant_endpoints.clone(),
    ))
    .await
    .unwrap();
    let telemetry = saboteur.declare_subscriber(keys.plant_telemetry()).await.unwrap();
    let publisher = saboteur.declare_publisher(keys.command()).await.unwrap();
    let live = loop {
        let t = next(&telemetry).await;
        if t.k >= 100 {
            break t;
        }
    };
    // It copies the run and the bound controller's id from what it reads on the bus.
    let (run, bound) = (live.run_id, live.bound_controller);
    assert_ne!(bound, 0, "a controller is bound");
    let forged = |robot: &str, run_id: u64, controller_id: u64, torque: [f64; 2]| {
        encode(&Command {
            robot: robot.into(),
            run_id,
            controller_id,
            k: 0,
            computed_from_k: 0,
            torque_nm: Some(torque),
            state_send_time_ns: 0,
            recv_time_ns: 0,
            send_time_ns: 0,
        })
        .unwrap()
    };
    let good = |robot: &str, torque: [f64; 2]| forged(robot, run, bound, torque);
    for i in 0..50u8 {
        publisher.put(vec![i; usize::from(i)]).await.unwrap(); // garbage, 0..49 bytes
        let mut other_version = good(keys.robot(), [1.0, 2.0]);
        other_version[2] = PROTOCOL_VERSION + 1;
        publisher.put(other_version).await.unwrap();
    }
    for _ in 0..10 {
        publisher.put(good("another-robot", [1.0, 2.0])).await.unwrap();
        publisher.put(good(keys.robot(), [f64::NAN, 2.0])).await.unwrap();
        publisher.put(good(keys.robot(), [2e6, 2.0])).await.unwrap();
        publisher.put(forged(keys.robot(), run ^ 1, bound, [1.0, 2.0])).await.unwrap();
        publisher.put(forged(keys.robot(), run, bound ^ 1, [1.0, 2.0])).await.unwrap();
    }
    // Wait (by message) until the plant has counted all of them, then check it keeps going.
    let counted = loop {
        let t = next(&telemetry).await;
        let r = t.rejected;
        if r.malformed >= 50
            && r.wrong_version >= 50
            && r.wrong_robot >= 10
            && r.non_finite >= 10
            && r.implausible >= 10
            && r.wrong_run >= 10
            && r.foreign_controller >= 10
        {
            break t;
        }
    };
    let r = counted.rejected;
    assert_eq!((r.malformed, r.wrong_version, r.wrong_robot, r.non_finite), (50, 50, 10, 10));
    assert_eq!((r.implausible, r.wrong_run, r.foreign_controller), (10, 10, 10));
    assert_eq!(counted.bound_controller, bound, "the binding did not move");
    while next(&telemetry).await.k < counted.k + 500 {}
    stop.store(true, Ordering::Relaxed);
    let outcome =
        tokio::time::timeout(Duration::from_secs(60), handle.join()).await.unwrap().unwrap();
    assert!(outcome.plant.interrupted);
    assert_eq!(outcome.plant.network.timeouts, 0, "the loop never stalled");
    assert_eq!(outcome.plant.network.rejected.total(), 150);
    assert_eq!(outcome.plant.network.controller_bindings, 1);
    // The rejected commands never reached the actuator: the run is the offline one.
    let n = outcome.plant.records.len();
    assert!(n > 600);
    let offline = offline_torques(kind, &Scenario::paper().with_duration(n as f64 * 1e-3), None, 0);
    assert_bit_identical(&networked_torques(&outcome), &offline, "with garbage");
    let _ = saboteur.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_agent_told_only_to_connect_listens_nowhere() {
    // A zenoh peer listens on every interface by default; an agent given only `--connect` must
    // not (nobody asked it to be reachable).
    let listener =
        slidewire::harness::session::open_session(&SessionOptions::listening("tcp/127.0.0.1:0"))
            .await
            .unwrap();
    let endpoints = slidewire::harness::session::locators(&listener).await;
    assert_eq!(endpoints.len(), 1, "{endpoints:?}");
    let connecting =
        slidewire::harness::session::open_session(&SessionOptions::connecting(endpoints))
            .await
            .unwrap();
    assert_eq!(slidewire::harness::session::locators(&connecting).await, Vec::<String>::new());
    let _ = connecting.close().await;
    let _ = listener.close().await;
}

/// A scenario unlike the paper's in every part the controller must learn from the plant: its
/// arm, nominal model, disturbance, reference, initial state and actuator.
fn other_scenario() -> Scenario {
    let text = r#"
duration_s = 2.0
control_period_s = 0.001
substeps = 5
actuator_limit_nm = 80.0
safe_torque = "gravity_hold"
settling_tolerance_rad = 0.002

[initial]
q_rad = [0.5, -0.25]
qdot_rad_s = [0.1, 0.0]

[arm]
l1_m = 0.9
l2_m = 0.7
m1_kg = 0.8
m2_kg = 1.2
i1_kg_m2 = 4.0
i2_kg_m2 = 3.0
g_m_s2 = 9.81

[nominal]
l1_m = 0.9
l2_m = 0.7
m1_kg = 1.0
m2_kg = 1.0
i1_kg_m2 = 4.5
i2_kg_m2 = 3.5
g_m_s2 = 9.81

[disturbance]
kind = "none"

[reference]
kind = "sines"
offset_rad = [0.6, -0.2]
[[reference.terms]]
amplitude_rad = [0.3, 0.2]
frequency_hz = 0.5
phase_rad = [0.0, 1.0]
"#;
    Scenario::from_toml_str(text).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_controller_runs_the_scenario_the_plant_describes() {
    // The controller's configuration names no reference, nominal model or actuator: it builds
    // them from the scenario in the plant's run description, so the lockstep loop is the
    // offline loop of this scenario, bit for bit.
    let scenario = other_scenario();
    let limit = scenario.plant.torque_limit_nm;
    let (plant, controller) =
        configs("scenario", ControllerKind::AnfsmcAs, &scenario, LoopMode::Lockstep);
    let outcome = pair(plant, controller).await;
    assert_eq!(outcome.controller.steps, 2_000);
    let offline = offline_torques(ControllerKind::AnfsmcAs, &scenario, limit, 0);
    assert_bit_identical(&networked_torques(&outcome), &offline, "anfsmc-as on a user scenario");
    // And not the paper's loop by accident.
    let paper =
        offline_torques(ControllerKind::AnfsmcAs, &Scenario::paper().with_duration(2.0), limit, 0);
    assert_ne!(offline[1..100], paper[1..100]);
    let described = outcome.controller.scenario.as_ref().unwrap();
    assert_eq!(Scenario::from_toml_str(&described.scenario_toml).unwrap(), scenario);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_scenario_the_law_cannot_serve_is_refused_with_the_reason() {
    // No nominal model: every paper law uses one, so the controller refuses the run, and the
    // pair's error says why (not only that the plant then found no controller).
    let scenario = Scenario { nominal: None, ..other_scenario() };
    let scenario = Scenario { safe_torque: slidewire_plant::SafeTorque::Zero, ..scenario };
    let (mut plant, controller) =
        configs("unservable", ControllerKind::Anfsmc, &scenario, LoopMode::Lockstep);
    plant.lockstep_timeout = Duration::from_millis(200);
    plant.lockstep_give_up = Duration::from_secs(1);
    let err = tokio::time::timeout(
        Duration::from_secs(120),
        slidewire::harness::pair::run_pair(plant, controller, Arc::new(AtomicBool::new(false))),
    )
    .await
    .expect("the refused run did not end")
    .err()
    .expect("a scenario without a nominal model ran");
    let text = format!("{err:#}");
    assert!(text.contains("cannot serve") && text.contains("[nominal]"), "{text}");
}

/// The report's wall time (and so its steps/s) ends when the loop closed its last sample, not
/// when the plant's thread noticed: with zenoh's callback running the loop that thread looks
/// only every 20 ms here, and a short run's rate read up to several times too low (a 10 s
/// scenario's by up to 6 %). Bounds from the run's own stamps: its sink's first and last
/// records, and its longest round trip (the first sample's wait at most). zenoh's receive
/// thread stamps the records and runs the loop, so nothing but a preemption of that one thread
/// comes between the stamps and the run's start and end.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lockstep_run_s_wall_time_ends_at_its_last_sample_not_when_it_was_noticed() {
    use slidewire_plant::agent::{PlantRecord, RecordSink};
    use std::sync::Mutex;
    use std::time::Instant;
    struct Stamps(Arc<Mutex<Vec<Instant>>>);
    impl RecordSink for Stamps {
        fn record(&mut self, _: &PlantRecord) {
            self.0.lock().unwrap().push(Instant::now());
        }
    }
    let scenario = Scenario::paper().with_duration(0.05);
    for wait in [LoopWait::CallbackSpin, LoopWait::Callback] {
        let (mut plant, controller) =
            configs("wall", ControllerKind::Anfsmc, &scenario, LoopMode::Lockstep);
        plant.lockstep_wait = wait;
        // A check every 20 ms (a tenth of the timeout, at most 20 ms).
        plant.lockstep_timeout = Duration::from_secs(1);
        let stamps = Arc::new(Mutex::new(Vec::new()));
        let sink: Box<dyn RecordSink> = Box::new(Stamps(stamps.clone()));
        let stop = Arc::new(AtomicBool::new(false));
        let handle = slidewire::harness::pair::start_pair_into(plant, controller, stop, Some(sink))
            .await
            .unwrap();
        let outcome = tokio::time::timeout(Duration::from_secs(120), handle.join())
            .await
            .expect("the run did not end")
            .unwrap();
        let n = &outcome.plant.network;
        let stamps = stamps.lock().unwrap();
        assert_eq!((n.samples_run, stamps.len()), (50, 50), "{wait:?}");
        let span = (stamps[49] - stamps[0]).as_secs_f64();
        let first_wait = n.rtt_us.max_us * 1e-6;
        // 5 ms for the µs of work around the stamps, preempted on a loaded machine (the
        // noticing came up to 20 ms late, 16.7 ms in a run of 3.3 ms here).
        let bound = span + first_wait + 5e-3;
        assert!(
            n.wall_time_s >= span && n.wall_time_s <= bound,
            "{wait:?}: wall {:.2} ms, records {:.2} ms apart, longest round trip {:.2} ms",
            n.wall_time_s * 1e3,
            span * 1e3,
            first_wait * 1e3
        );
        assert!((n.steps_per_s - 50.0 / n.wall_time_s).abs() < 1e-6, "{wait:?}");
    }
}

/// A panic in the plant's loop (here in the record sink a user handed it) does not take the
/// run's figures with it: the run fails with the panic's message and the report of every sample
/// before it, whichever thread ran the loop (the plant's own, or zenoh's callback).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panic_in_the_plant_loop_keeps_the_run_s_record() {
    use slidewire_plant::agent::{PlantAgentError, PlantRecord, PlantRunFailed, RecordSink};
    struct PanicAt(u64);
    impl RecordSink for PanicAt {
        fn record(&mut self, r: &PlantRecord) {
            assert!(r.k < self.0, "the sink failed at k = {}", r.k);
        }
    }
    let scenario = Scenario::paper().with_duration(1.0);
    for wait in [LoopWait::CallbackSpin, LoopWait::Adaptive, LoopWait::Callback] {
        let (mut plant, controller) =
            configs("panic", ControllerKind::Anfsmc, &scenario, LoopMode::Lockstep);
        plant.lockstep_wait = wait;
        let stop = Arc::new(AtomicBool::new(false));
        let sink: Box<dyn RecordSink> = Box::new(PanicAt(300));
        let handle = slidewire::harness::pair::start_pair_into(plant, controller, stop, Some(sink))
            .await
            .unwrap();
        let err = tokio::time::timeout(Duration::from_secs(120), handle.join())
            .await
            .expect("the failed run did not end")
            .err()
            .expect("a run whose sink panicked succeeded");
        let failed = err.downcast_ref::<PlantRunFailed>().unwrap_or_else(|| panic!("{err:#}"));
        assert!(matches!(&failed.error, PlantAgentError::Panicked(_)), "{wait:?}: {err:#}");
        if wait == LoopWait::Adaptive {
            assert!(err.to_string().contains("the sink failed at k = 300"), "{err:#}");
        }
        let report = failed.report.as_deref().expect("no report of the failed run");
        assert_eq!(report.network.samples_run, 300, "{wait:?}");
        assert_eq!(report.records.len(), 300, "{wait:?}");
        assert_eq!(report.network.safe_torque_periods, 0, "{wait:?}");
        assert!(report.records.iter().all(|r| r.command_from_k == Some(r.k)), "{wait:?}");
    }
}

/// The plant's own injected loss of states is counted once, as `injected_drops`: not also as
/// missed commands (no command was due for a state never sent); the controller, which cannot
/// tell, counts each as a missed state. Lockstep: every sent state gets its command, so the
/// books are exact.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_state_the_plant_dropped_itself_is_not_also_a_missed_command() {
    let scenario = Scenario::paper().with_duration(2.0);
    let (mut plant, controller) =
        configs("ownloss", ControllerKind::Anfsmc, &scenario, LoopMode::Lockstep);
    plant.inject_out = LinkSpec { loss: 0.1, ..LinkSpec::default() };
    let outcome = pair(plant, controller).await;
    let n = &outcome.plant.network;
    assert!(n.injected_drops > 100, "{n:?}");
    assert_eq!(n.commands_missed, 0, "{n:?}");
    assert_eq!(n.messages_sent + n.injected_drops, 2000, "{n:?}");
    // The controller missed exactly the dropped states (but a dropped last state, which it
    // cannot know was due).
    let missed = outcome.controller.states_missed;
    assert!(missed <= n.injected_drops && missed + 2 >= n.injected_drops, "{missed} vs {n:?}");
}

/// In real time the plant's `commands_missed` is a running total: an independent reader of
/// its telemetry never sees it go down (it was a gauge of "commands in flight" before), and a
/// command that came late is not counted missed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn commands_missed_never_goes_down_in_real_time() {
    let scenario = Scenario::paper().with_duration(3.0);
    let (plant_cfg, controller_cfg) =
        configs("gauge", ControllerKind::Anfsmc, &scenario, LoopMode::RealTime);
    let keys = plant_cfg.keys.clone();
    let handle =
        start_pair(plant_cfg, controller_cfg, Arc::new(AtomicBool::new(false))).await.unwrap();
    let reader = slidewire::harness::session::open_session(&SessionOptions::connecting(
        handle.plant_endpoints.clone(),
    ))
    .await
    .unwrap();
    let telemetry = reader.declare_subscriber(keys.plant_telemetry()).await.unwrap();
    let (mut last, mut seen, mut late) = (0u64, 0u64, 0u64);
    loop {
        let t = next(&telemetry).await;
        assert!(t.commands_missed >= last, "commands_missed went down at k = {}", t.k);
        last = t.commands_missed;
        late = late.max(t.late_commands);
        seen += 1;
        if t.k + 1 >= 3000 {
            break;
        }
    }
    let outcome = tokio::time::timeout(Duration::from_secs(60), handle.join())
        .await
        .expect("the run did not end")
        .unwrap();
    assert!(seen > 2000, "{seen} telemetry messages");
    let n = &outcome.plant.network;
    assert!(last <= n.commands_missed, "the telemetry said {last}, the report {n:?}");
    // The books balance: every state sent is answered (a late or stale command too) or missed,
    // once. Nothing else is missed, however late the commands came on a loaded machine (its
    // lateness is not luck to bet on: a stall of a few ms makes zenoh drop commands, which
    // its loop publishers do rather than block, and those are missed, rightly).
    assert_eq!(n.states_republished, 0, "{n:?}");
    // (Received counts a sample as it arrives: the last state's command can come after the
    // loop's end, received and missed both.)
    let answered =
        n.messages_received - n.command_queue_drops - (n.messages_rejected - n.rejected.stale);
    let books = n.commands_missed + answered;
    assert!(
        (n.messages_sent..=n.messages_sent + 1).contains(&books),
        "{n:?} (late commands {late})"
    );
    let c = &outcome.controller;
    assert!(c.commands_sent <= n.messages_sent && c.commands_sent >= answered, "{c:?} vs {n:?}");
    let _ = reader.close().await;
}

/// A controller made by hand for the plant on `session`: alive on `keys` as `id`, it answers
/// each state for which `torque` gives an answer with a command of that torque (`None`: "no
/// command yet"), on a session of its own connected to the plant's. It answers while it lives.
struct ScriptedController {
    session: zenoh::Session,
    _alive: zenoh::liveliness::LivelinessToken,
    _states: zenoh::pubsub::Subscriber<()>,
}

impl ScriptedController {
    async fn start(
        session: &zenoh::Session,
        keys: &slidewire_protocol::Keys,
        id: u64,
        torque: impl Fn(&slidewire_protocol::StateSample) -> Option<Option<[f64; 2]>>
        + Send
        + Sync
        + 'static,
    ) -> Self {
        use slidewire::harness::session::{locators, open_session};
        use slidewire_protocol::StateSample;
        use slidewire_protocol::session::now_unix_ns;
        use zenoh::Wait as _;
        let other =
            open_session(&SessionOptions::connecting(locators(session).await)).await.unwrap();
        let publisher = other.declare_publisher(keys.command()).await.unwrap();
        let _alive = other.liveliness().declare_token(keys.alive_controller(id)).await.unwrap();
        let _states = other
            .declare_subscriber(keys.state())
            .callback(move |s| {
                let Ok(state) = decode::<StateSample>(&s.payload().to_bytes()) else { return };
                let Some(torque_nm) = torque(&state) else { return };
                let now = now_unix_ns();
                let answer = Command {
                    robot: state.robot,
                    run_id: state.run_id,
                    controller_id: id,
                    k: state.k,
                    computed_from_k: state.k,
                    torque_nm,
                    state_send_time_ns: state.send_time_ns,
                    recv_time_ns: now,
                    send_time_ns: now,
                };
                let _ = publisher.put(encode(&answer).unwrap()).wait();
            })
            .await
            .unwrap();
        Self { session: other, _alive, _states }
    }
}

/// A "controller" that answers every state without a torque ("no command yet", forever) binds
/// nothing, feeds no clock and is never applied: the lockstep plant runs the safe torque, and
/// gives up after `lockstep_give_up` as if nobody answered (before, it bound the plant and held
/// the arm on the safe torque for the whole run, and a standby could never take over).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_controller_that_only_answers_without_a_torque_binds_nothing_and_the_plant_gives_up() {
    use slidewire::harness::session::open_session;
    use slidewire_plant::agent::{PlantAgentError, run_plant};
    let scenario = Scenario::paper().with_duration(600.0);
    let (mut plant, _) = configs("notorque", ControllerKind::Anfsmc, &scenario, LoopMode::Lockstep);
    plant.lockstep_timeout = Duration::from_millis(100);
    plant.lockstep_give_up = Duration::from_secs(1);
    plant.record = false;
    let keys = plant.keys.clone();
    let session = open_session(&SessionOptions::listening("tcp/127.0.0.1:0")).await.unwrap();
    let forger = ScriptedController::start(&session, &keys, 0x5eed, |_| Some(None)).await;
    let s = session.clone();
    let run = tokio::task::spawn_blocking(move || run_plant(&s, &plant, &AtomicBool::new(false)));
    let failed = tokio::time::timeout(Duration::from_secs(120), run)
        .await
        .expect("the plant went on with a controller that never commands")
        .unwrap()
        .expect_err("a run without a single torque succeeded");
    assert!(matches!(failed.error, PlantAgentError::ControllerGone { .. }), "{failed}");
    let n = &failed.report.as_deref().expect("the failed run's report").network;
    assert_eq!((n.controller_bindings, n.bound_controller.as_deref()), (0, None), "{n:?}");
    assert!(n.samples_run > 10, "{n:?}");
    assert_eq!(n.safe_torque_periods, n.samples_run, "{n:?}");
    let _ = forger.session.close().await;
    let _ = session.close().await;
}

/// In real time a period either applies a command (late if it answered an older state) or runs
/// the safe torque: never both. A controller that answers the first 200 states and then falls
/// silent leaves the rest of the run on the safe torque, and those periods are not also late
/// commands (before, every period after the silence counted as both).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_period_on_the_safe_torque_is_not_also_a_late_command() {
    use slidewire::harness::session::open_session;
    use slidewire_plant::agent::run_plant;
    const ANSWERED: u64 = 200;
    let scenario = Scenario::paper().with_duration(2.0);
    let (mut plant, _) = configs("silent", ControllerKind::Anfsmc, &scenario, LoopMode::RealTime);
    plant.record = false;
    let keys = plant.keys.clone();
    let session = open_session(&SessionOptions::listening("tcp/127.0.0.1:0")).await.unwrap();
    let other = ScriptedController::start(&session, &keys, 0x51e7, |state| {
        (state.k < ANSWERED).then_some(Some([0.0, 0.0]))
    })
    .await;
    let s = session.clone();
    let run = tokio::task::spawn_blocking(move || run_plant(&s, &plant, &AtomicBool::new(false)));
    let report = tokio::time::timeout(Duration::from_secs(60), run)
        .await
        .expect("the run did not end")
        .unwrap()
        .expect("the run failed");
    let n = &report.network;
    assert_eq!((n.samples_run, n.watchdog_trips), (2000, 1), "{n:?}");
    // The silence runs on the safe torque from the watchdog's trip (20 ms after it began) on.
    assert!(n.safe_torque_periods >= 2000 - ANSWERED - 100, "{n:?}");
    // Disjoint: a period applied a command or ran the safe torque.
    assert!(n.late_commands + n.safe_torque_periods <= n.samples_run, "{n:?}");
    let _ = other.session.close().await;
    let _ = session.close().await;
}

/// A state is evidence, not an order: one forged state far ahead of the run (a copy of a live
/// state with `k + 10⁸`, as a forger on the bus would send) is refused, counted and warned
/// about, and the controller goes on answering the real states: the lockstep run stays the
/// offline loop to the bit (before, the controller refused every real state after it).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_forged_state_far_ahead_is_refused_and_the_real_ones_are_still_answered() {
    use slidewire_protocol::StateSample;
    let scenario = Scenario::paper().with_duration(2.0);
    let kind = ControllerKind::Anfsmc;
    let (mut plant_cfg, controller_cfg) = configs("jump", kind, &scenario, LoopMode::Lockstep);
    // The run starts once the forger listens (it poses as a dashboard): a 2 s lockstep run is
    // over in well under a second, before a late subscriber would see a state.
    plant_cfg.wait_for_dashboard = true;
    let keys = plant_cfg.keys.clone();
    let handle =
        start_pair(plant_cfg, controller_cfg, Arc::new(AtomicBool::new(false))).await.unwrap();
    let forger = slidewire::harness::session::open_session(&SessionOptions::connecting(
        handle.plant_endpoints.clone(),
    ))
    .await
    .unwrap();
    let states = forger.declare_subscriber(keys.state()).await.unwrap();
    let publisher = forger.declare_publisher(keys.state()).await.unwrap();
    let _listening = forger
        .liveliness()
        .declare_token(slidewire_protocol::keys::dashboard_alive(keys.prefix(), "forger"))
        .await
        .unwrap();
    let live = common::observer::live_state(&states, 200).await;
    // Read no more: a full subscriber queue would hold zenoh's delivery to the forger back.
    drop(states);
    for jump in [100_000_000u64, 1_500] {
        let k = live.k + jump;
        let forged = StateSample { k, t_s: k as f64 * 1e-3, ..live.clone() };
        assert!(k < 2_000 || jump > 1_000_000);
        publisher.put(encode(&forged).unwrap()).await.unwrap();
    }
    let outcome = tokio::time::timeout(Duration::from_secs(120), handle.join())
        .await
        .expect("the run did not end")
        .unwrap();
    assert_eq!(outcome.controller.steps, 2_000, "every real state answered");
    assert!(outcome.controller.states_rejected >= 2, "{}", outcome.controller.states_rejected);
    assert_eq!(outcome.plant.network.timeouts, 0);
    let offline = offline_torques(kind, &scenario, None, 0);
    assert_bit_identical(&networked_torques(&outcome), &offline, "with a forged state");
    let _ = forger.close().await;
}

/// States are evidence: a forger on the bus answers each live state at once with the next one,
/// its pose 0.5 rad off (the attack that drove a controller's torques past 10⁶ N·m): no forged
/// state reaches the law. Each one is refused (as impossible motion when it comes before the
/// real one, as a second source when after, as old when later still), counted, and the lockstep
/// run stays the offline loop to the bit.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn forged_poses_one_period_ahead_never_reach_the_law() {
    use slidewire_protocol::StateSample;
    const FORGED: std::ops::Range<u64> = 200..400;
    let scenario = Scenario::paper().with_duration(2.0);
    let kind = ControllerKind::Anfsmc;
    let (mut plant_cfg, controller_cfg) = configs("pose", kind, &scenario, LoopMode::Lockstep);
    plant_cfg.wait_for_dashboard = true;
    let keys = plant_cfg.keys.clone();
    let handle =
        start_pair(plant_cfg, controller_cfg, Arc::new(AtomicBool::new(false))).await.unwrap();
    let forger = slidewire::harness::session::open_session(&SessionOptions::connecting(
        handle.plant_endpoints.clone(),
    ))
    .await
    .unwrap();
    // Its own forgeries do not come back to it (it forges from the plant's states only).
    let publisher = forger
        .declare_publisher(keys.state())
        .allowed_destination(zenoh::sample::Locality::Remote)
        .await
        .unwrap();
    let states = forger.declare_subscriber(keys.state()).await.unwrap();
    let _listening = forger
        .liveliness()
        .declare_token(slidewire_protocol::keys::dashboard_alive(keys.prefix(), "forger"))
        .await
        .unwrap();
    // Answers each live state as soon as it has it, as an attacker would.
    let forging = tokio::spawn(async move {
        let mut sent = 0;
        while let Ok(s) = states.recv_async().await {
            let Ok(live) = decode::<StateSample>(&s.payload().to_bytes()) else { continue };
            if FORGED.contains(&live.k) {
                let k = live.k + 1;
                let mut forged = StateSample { k, t_s: k as f64 * 1e-3, ..live };
                forged.q_rad[0] += 0.5;
                publisher.put(encode(&forged).unwrap()).await.unwrap();
                sent += 1;
            }
            if live.k + 1 >= FORGED.end {
                break;
            }
        }
        sent
    });
    let outcome = tokio::time::timeout(Duration::from_secs(120), handle.join())
        .await
        .expect("the run did not end")
        .unwrap();
    let sent = tokio::time::timeout(Duration::from_secs(60), forging).await.unwrap().unwrap();
    let c = &outcome.controller;
    println!(
        "{sent} forged states sent; refused: {} in all, {} impossible motion, {} second source",
        c.states_rejected, c.states_impossible_motion, c.states_second_source
    );
    assert_eq!(sent, FORGED.end - FORGED.start, "the forger forged");
    assert_eq!(c.steps, 2_000, "every real state answered, and nothing else");
    assert!(c.states_rejected >= FORGED.end - FORGED.start, "{}", c.states_rejected);
    let offline = offline_torques(kind, &scenario, None, 0);
    assert_bit_identical(&networked_torques(&outcome), &offline, "with forged poses");
    let _ = forger.close().await;
}

/// A plant process's robots share one pacing thread in real time: a robot at another period
/// is refused with the reason, before anything of it is declared, and the others still run
/// (here to their end on the safe torque, since no controller runs: each fails alone, with its
/// record); robots of two modes are refused together.
#[test]
fn a_lab_refuses_a_robot_it_cannot_pace_and_runs_the_others() {
    use slidewire_plant::agent::{PlantAgentError, run_plants};
    let session = zenoh::Wait::wait(zenoh::open(
        SessionOptions::listening("tcp/127.0.0.1:0").to_config().unwrap(),
    ))
    .unwrap();
    let scenario = Scenario::paper().with_duration(0.05);
    let robot = |tag: &str, period_s: f64, mode: LoopMode| {
        let (mut plant, _) = configs(tag, ControllerKind::Anfsmc, &scenario, mode);
        plant.plant.control_period_s = period_s;
        plant.wait_for_controller = Duration::from_millis(10);
        (plant, None)
    };
    let stop = AtomicBool::new(false);
    let runs = run_plants(
        &session,
        vec![
            robot("lab-a", 1e-3, LoopMode::RealTime),
            robot("lab-b", 2e-3, LoopMode::RealTime),
            robot("lab-c", 1e-3, LoopMode::RealTime),
        ],
        &stop,
    );
    assert_eq!(runs.len(), 3);
    for i in [0, 2] {
        let failed = runs[i].as_ref().expect_err("no controller: no command applied");
        assert!(matches!(failed.error, PlantAgentError::NoCommandApplied { .. }), "{failed}");
        let report = failed.report.as_ref().expect("its record is kept");
        assert_eq!(report.network.samples_run, 50);
        assert_eq!(report.network.safe_torque_periods, 50);
    }
    let refused = runs[1].as_ref().expect_err("another period");
    assert!(refused.report.is_none());
    assert!(refused.to_string().contains("one pacing thread paces them all"), "{refused}");
    let mixed = run_plants(
        &session,
        vec![robot("lab-d", 1e-3, LoopMode::RealTime), robot("lab-e", 1e-3, LoopMode::Lockstep)],
        &stop,
    );
    for run in &mixed {
        let e = run.as_ref().expect_err("two modes");
        assert!(e.to_string().contains("in one mode"), "{e}");
    }
}

/// A lab's pacing thread latches every robot's command before it integrates any period, and
/// each robot's lateness is measured at its own latch: a robot whose model takes 3 ms a step (a
/// slow user simulator) does not make the robot after it late (before, the second robot's
/// every period was at least 3 ms late, and a lab of eight arms made its eighth robot later
/// than its first by seven integrations).
#[test]
fn a_slow_robot_of_a_lab_does_not_make_the_next_one_late() {
    use slidewire_plant::agent::{PlantAgentError, run_plants};
    use slidewire_plant::{Plant, PlantEntry, PlantError, PlantState, SimulatedArm};
    const SLOW: Duration = Duration::from_millis(3);
    struct Slow(SimulatedArm);
    impl Plant for Slow {
        fn state(&self) -> PlantState {
            self.0.state()
        }
        fn step(&mut self, tau_applied_nm: Vec2) -> Result<(), PlantError> {
            std::thread::sleep(SLOW);
            self.0.step(tau_applied_nm).map(drop)
        }
        fn reset(&mut self) {
            self.0.reset();
        }
    }
    let session = zenoh::Wait::wait(zenoh::open(
        SessionOptions::listening("tcp/127.0.0.1:0").to_config().unwrap(),
    ))
    .unwrap();
    let scenario = Scenario::paper().with_duration(0.2);
    let robot = |tag: &str, slow: bool| {
        let (mut plant, _) = configs(tag, ControllerKind::Anfsmc, &scenario, LoopMode::RealTime);
        // 10 ms periods: the slow robot's 3 ms fit in each tick.
        plant.plant.control_period_s = 10e-3;
        plant.samples = 20;
        plant.wait_for_controller = Duration::from_millis(10);
        if slow {
            plant.model = PlantEntry::new("slow-arm", "the arm, 3 ms a step", |c| {
                Ok(Slow(SimulatedArm::new(c.clone())?))
            });
        }
        (plant, None)
    };
    let stop = AtomicBool::new(false);
    let runs = run_plants(&session, vec![robot("slow-a", true), robot("slow-b", false)], &stop);
    for (run, who) in runs.iter().zip(["the slow robot", "the robot after it"]) {
        // No controller runs: each ends on the safe torque, with its record.
        let failed = run.as_ref().expect_err("no controller: no command applied");
        assert!(matches!(failed.error, PlantAgentError::NoCommandApplied { .. }), "{failed}");
        let n = &failed.report.as_ref().expect("its record is kept").network;
        assert_eq!(n.samples_run, 20, "{who}");
        let lateness = n.period_lateness_us.as_ref().expect("real time measures lateness");
        assert_eq!(lateness.count, 20, "{who}");
        // Before, the second robot's median was above 3 000 µs, every period.
        let bound = SLOW.as_secs_f64() * 1e6 / 2.0;
        assert!(lateness.p50_us < bound, "{who}: lateness p50 {} µs", lateness.p50_us);
    }
}

/// A plant under `--auth-key` names in its report only the law its robot's controller tells
/// with the robot's key: a forger answering the controller's run-description query with a law
/// of its own (untagged) is not believed (before, the first answer with a name was taken).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_keyed_plant_learns_its_controller_s_law_only_from_a_tagged_answer() {
    use slidewire::harness::session::{learn_controller_name, locators, open_session};
    use slidewire_protocol::session::declare_info_queryable;
    use slidewire_protocol::{AgentKind, AuthKey, Keys, RunInfo};
    let keys = Keys::new("slidewire", &format!("lawname-{}", std::process::id())).unwrap();
    let key = AuthKey::from_bytes([9; slidewire_protocol::auth::KEY_LEN]);
    let info = |law: &str, id: u64| RunInfo {
        protocol_version: PROTOCOL_VERSION,
        robot: keys.robot().to_owned(),
        agent: AgentKind::Controller,
        run_id: 0,
        instance_id: id,
        scenario: None,
        controller: Some(law.to_owned()),
        parameters_toml: String::new(),
        started_time_ns: 1,
        software_version: String::new(),
    };
    let plant = open_session(&SessionOptions::listening("tcp/127.0.0.1:0")).await.unwrap();
    let other = open_session(&SessionOptions::connecting(locators(&plant).await)).await.unwrap();
    let forged = info("forged-law", 0xf0);
    let _forger =
        declare_info_queryable(&other, keys.info(AgentKind::Controller), &forged, None).unwrap();
    // `once`: one try; else asked again until an answer is believed (bounded by the timeout).
    let ask = |auth: Option<AuthKey>, once: bool| {
        let (s, keys) = (plant.clone(), keys.clone());
        let asked = tokio::task::spawn_blocking(move || {
            learn_controller_name(&s, &keys, auth.as_ref(), &AtomicBool::new(once))
        });
        async move {
            tokio::time::timeout(Duration::from_secs(30), asked)
                .await
                .expect("no answer was believed")
                .unwrap()
        }
    };
    // Only the forger answers: an unkeyed plant believes it (so its answer is heard), a keyed
    // one names no law.
    assert_eq!(ask(None, false).await.as_deref(), Some("forged-law"));
    assert_eq!(ask(Some(key.clone()), true).await, None);
    let real = info("anfsmc", 0xc0);
    let _controller =
        declare_info_queryable(&other, keys.info(AgentKind::Controller), &real, Some(&key))
            .unwrap();
    assert_eq!(ask(Some(key), false).await.as_deref(), Some("anfsmc"));
    let _ = other.close().await;
    let _ = plant.close().await;
}
