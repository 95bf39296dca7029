//! One control step of each controller (criterion). Target: ≤ 300 ns for ANFSMC-AS.
//!
//! Each step is followed by a `reset`, so the memory (b̂, ζ) is the initial one every time:
//! for ANFSMC-AS that is the worst case, with the compensator active and the actuator
//! saturated. The `(dead zone)` case is the step of the rest of a run.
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

criterion_group!(benches, control_step);
criterion_main!(benches);
