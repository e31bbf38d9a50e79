//! Pure-solver scaling on linear-quadratic problems: one ILQR iteration
//! (linearize + backward pass + line search) at sizes (n, m, N). Criterion's
//! throughput is in knots, so time per iteration per knot = 1 / throughput.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use ilqr::bench_problems::{lq_problem, LQ_SIZES};
use ilqr::core::{stages::IterationStages, Options};

fn scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("lq_iteration");
    for (n, m, horizon) in LQ_SIZES {
        let problem = lq_problem(n, m, horizon).unwrap();
        let u0 = vec![0.0; horizon * m];
        let mut st = IterationStages::new(&problem, &u0, Options::default()).unwrap();
        group.throughput(Throughput::Elements(horizon as u64));
        group.bench_function(
            BenchmarkId::from_parameter(format!("n{n}_m{m}_N{horizon}")),
            |b| {
                b.iter(|| {
                    st.linearize().unwrap();
                    st.backward_pass().unwrap();
                    st.line_search().unwrap()
                })
            },
        );
    }
    group.finish();
}

criterion_group!(benches, scaling);
criterion_main!(benches);
