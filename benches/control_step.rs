//! One control step of each controller (criterion). Target: ≤ 300 ns for ANFSMC-AS.
//!
//! Each step is followed by a `reset`, so the memory (b̂, ζ) is the initial one every time:
//! for ANFSMC-AS that is the worst case, with the compensator active and the actuator
//! saturated. The `(dead zone)` case is the step of the rest of a run.
//!
//! Also the cost of end-to-end message authentication (PROTOCOL.md, "Authentication") on one
//! state message, beside decoding it: target ≤ 2 µs per message.
//!
//! `cargo bench --bench control_step`

#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use slidewire_controller::{JointState, LawSetup, ParamSet, Reference, Registry};
use slidewire_plant::Vec2;

fn control_step(c: &mut Criterion) {
    let params = ParamSet::defaults();
    let mut group = c.benchmark_group("control_step");
    // A state in the transient (errors outside δ for joint 1, inside for joint 2) so every
    // branch of f and the saturated compensator path are exercised.
    let x = JointState { q: Vec2::new(0.9, 1.6), qdot: Vec2::new(0.4, -0.3) };
    let r = Reference::PAPER.sample(0.05);
    let laws = Registry::paper();
    let setup = LawSetup::paper(Some(50.0));
    for kind in laws.laws() {
        let Ok(mut law) = params.build(kind, &setup) else {
            continue;
        };
        group.bench_function(kind.name(), |b| {
            b.iter(|| {
                let out = law.step(black_box(&x), black_box(&r), 1e-3);
                law.reset();
                black_box(out)
            })
        });
    }
    // ANFSMC-AS as it runs after its first sample: ζ on the dead-zone boundary (ζ̇ = 0), the
    // compensator reduced to τ_sa = −Kd M0⁻¹ ζ.
    if let Ok(anfsmc_as) = laws.get("anfsmc-as")
        && let Ok(mut law) = params.build(&anfsmc_as, &setup)
    {
        let _ = law.step(&x, &r, 1e-3);
        group.bench_function("anfsmc-as (dead zone)", |b| {
            b.iter(|| black_box(law.step(black_box(&x), black_box(&r), 1e-3)))
        });
    }
    group.finish();
}

fn message_auth(c: &mut Criterion) {
    use slidewire_protocol::{AuthKey, Sealer, StateSample, decode, encode};
    let state = StateSample {
        robot: "arm1".into(),
        run_id: 0x1234_5678_9abc_def0,
        k: 4_321,
        t_s: 4.321,
        q_rad: [1.0, 1.5],
        qdot_rad_s: [0.1, -0.2],
        tau_applied_prev_nm: [12.0, -3.0],
        bound_controller: 0x0fed_cba9_8765_4321,
        send_time_ns: 1_765_000_000_123_456_789,
    };
    let bytes = encode(&state).unwrap_or_default();
    let key = AuthKey::from_bytes([0x42; 32]);
    let expr = "slidewire/arm1/state";
    let tag = key.tag(expr, &bytes);
    // What the agents hold: a sealer per key expression, its derived key computed once.
    let sealer = Sealer::new(key.clone(), expr);
    let mut group = c.benchmark_group("message_auth");
    group.bench_function("tag (sender)", |b| b.iter(|| black_box(sealer.tag(black_box(&bytes)))));
    group.bench_function("verify (receiver)", |b| {
        b.iter(|| black_box(sealer.verify(black_box(&bytes), Some(black_box(&tag[..])))))
    });
    group.bench_function("tag, key derived each time", |b| {
        b.iter(|| black_box(key.tag(expr, black_box(&bytes))))
    });
    group.bench_function("decode (for scale)", |b| {
        b.iter(|| black_box(decode::<StateSample>(black_box(&bytes)).is_ok()))
    });
    group.finish();
}

criterion_group!(benches, control_step, message_auth);
criterion_main!(benches);
