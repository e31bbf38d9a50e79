//! The parts of one ILQR iteration on the muscle arm (10 states, 6
//! controls, N = 50), at the default start u = 0.1: derivatives along the
//! trajectory, the backward pass, and the forward passes of the line search.

use biomech_models::problems::MuscleArmReach;
use criterion::{criterion_group, criterion_main, Criterion};
use ilqr::core::{stages::IterationStages, Options};
use std::hint::black_box;

fn stages(c: &mut Criterion) {
    let s = MuscleArmReach::default();
    let problem = s.problem().unwrap();
    let mut st = IterationStages::new(&problem, &s.initial_controls(), Options::default()).unwrap();
    st.linearize().unwrap();
    st.backward_pass().unwrap();
    let mut group = c.benchmark_group("muscle_arm_iteration");
    group.bench_function("linearize", |b| b.iter(|| st.linearize().unwrap()));
    group.bench_function("backward_pass", |b| {
        b.iter(|| black_box(st.backward_pass().unwrap()))
    });
    group.bench_function("line_search", |b| {
        b.iter(|| black_box(st.line_search().unwrap()))
    });
    group.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
