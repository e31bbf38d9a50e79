//! The backward pass (eq. 13–18 in its Q-function form) at the LQ bench
//! sizes, three ways: ours (`IterationStages::backward_pass`: plain loops
//! below 256 multiply–adds, faer above), and the same recursion written with
//! nalgebra — `DMatrix` with its operators (as a nalgebra user writes it)
//! and fixed-size `SMatrix`. N = 100, unconstrained, μ = 0.
//!
//! `peak`: the reference rate for small dense kernels on this machine, one
//! square product `C = A B` (n × n) with faer (the backward pass's own
//! kernel), throughput in multiply–adds (n³ per product), to compare the
//! backward pass's achieved rate with (BENCHMARKS.md counts its
//! multiply–adds per knot).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use ilqr::bench_problems::{lq_problem, values};
use ilqr::core::{stages::IterationStages, Options};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use std::hint::black_box;

const N: usize = 100;

/// One backward sweep with dynamic nalgebra matrices.
fn dmatrix_sweep(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    lxx: &DMatrix<f64>,
    luu: &DMatrix<f64>,
) -> f64 {
    let n = a.nrows();
    let mut vx = DVector::from_element(n, 0.1);
    let mut vxx = DMatrix::<f64>::identity(n, n);
    let mut dv = 0.0;
    for _ in 0..N {
        let qx = a.transpose() * &vx;
        let qu = b.transpose() * &vx;
        let va = &vxx * a;
        let qxx = lxx + a.transpose() * &va;
        let qux = b.transpose() * &va;
        let quu = luu + b.transpose() * (&vxx * b);
        let chol = quu.clone().cholesky().expect("Q_uu positive definite");
        let k = -chol.solve(&qu);
        let kk = -chol.solve(&qux);
        dv += k.dot(&qu);
        vx = &qx + kk.transpose() * (&quu * &k + &qu) + qux.transpose() * &k;
        let w = &quu * &kk + &qux;
        vxx = qxx + kk.transpose() * w + qux.transpose() * &kk;
        vxx = (&vxx + vxx.transpose()) * 0.5;
    }
    dv
}

/// The same sweep with fixed-size matrices.
fn smatrix_sweep<const NX: usize, const NU: usize>(
    a: &SMatrix<f64, NX, NX>,
    b: &SMatrix<f64, NX, NU>,
    lxx: &SMatrix<f64, NX, NX>,
    luu: &SMatrix<f64, NU, NU>,
) -> f64 {
    let mut vx = SVector::<f64, NX>::from_element(0.1);
    let mut vxx = SMatrix::<f64, NX, NX>::identity();
    let mut dv = 0.0;
    for _ in 0..N {
        let qx = a.transpose() * vx;
        let qu = b.transpose() * vx;
        let va = vxx * a;
        let qxx = lxx + a.transpose() * va;
        let qux = b.transpose() * va;
        let quu = luu + b.transpose() * (vxx * b);
        let chol = quu.cholesky().expect("Q_uu positive definite");
        let k = -chol.solve(&qu);
        let kk = -chol.solve(&qux);
        dv += k.dot(&qu);
        vx = qx + kk.transpose() * (quu * k + qu) + qux.transpose() * k;
        let w = quu * kk + qux;
        vxx = qxx + kk.transpose() * w + qux.transpose() * kk;
        vxx = (vxx + vxx.transpose()) * 0.5;
    }
    dv
}

fn matrices(n: usize, m: usize) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::from_row_slice(n, n, &values(1, n * n)) * (0.1 / (n as f64).sqrt());
    a += DMatrix::identity(n, n);
    let b = DMatrix::from_row_slice(n, m, &values(2, n * m)) * 0.1;
    (
        a,
        b,
        DMatrix::identity(n, n) * 0.01,
        DMatrix::identity(m, m) * 0.001,
    )
}

macro_rules! fixed {
    ($group:expr, $n:literal, $m:literal) => {{
        let (a, b, lxx, luu) = matrices($n, $m);
        let a = SMatrix::<f64, $n, $n>::from_iterator(a.iter().copied());
        let b = SMatrix::<f64, $n, $m>::from_iterator(b.iter().copied());
        let lxx = SMatrix::<f64, $n, $n>::from_iterator(lxx.iter().copied());
        let luu = SMatrix::<f64, $m, $m>::from_iterator(luu.iter().copied());
        $group.bench_function(
            BenchmarkId::new("nalgebra-smatrix", format!("n{}_m{}", $n, $m)),
            |bch| bch.iter(|| black_box(smatrix_sweep(&a, &b, &lxx, &luu))),
        );
    }};
}

fn kernels(c: &mut Criterion) {
    let mut group = c.benchmark_group("backward_pass");
    group.throughput(Throughput::Elements(N as u64));
    for (n, m) in [(2, 1), (4, 2), (10, 6), (20, 10), (50, 20)] {
        let problem = lq_problem(n, m, N).unwrap();
        let mut st = IterationStages::new(&problem, &vec![0.0; N * m], Options::default()).unwrap();
        st.linearize().unwrap();
        group.bench_function(BenchmarkId::new("ours", format!("n{n}_m{m}")), |bch| {
            bch.iter(|| black_box(st.backward_pass().unwrap()))
        });
        let (a, b, lxx, luu) = matrices(n, m);
        group.bench_function(
            BenchmarkId::new("nalgebra-dmatrix", format!("n{n}_m{m}")),
            |bch| bch.iter(|| black_box(dmatrix_sweep(&a, &b, &lxx, &luu))),
        );
    }
    fixed!(group, 2, 1);
    fixed!(group, 4, 2);
    fixed!(group, 10, 6);
    fixed!(group, 20, 10);
    group.finish();
}

fn peak(c: &mut Criterion) {
    use faer::{Accum, MatMut, MatRef, Par};
    let mut group = c.benchmark_group("peak");
    for n in [10usize, 20, 50] {
        let a = values(1, n * n);
        let b = values(2, n * n);
        let mut out = vec![0.0; n * n];
        group.throughput(Throughput::Elements((n * n * n) as u64));
        group.bench_function(BenchmarkId::new("faer_matmul", format!("n{n}")), |bch| {
            bch.iter(|| {
                faer::linalg::matmul::matmul(
                    MatMut::from_row_major_slice_mut(&mut out, n, n),
                    Accum::Replace,
                    MatRef::from_row_major_slice(&a, n, n),
                    MatRef::from_row_major_slice(&b, n, n),
                    1.0,
                    Par::Seq,
                );
                black_box(out[0])
            })
        });
    }
    group.finish();
}

criterion_group!(benches, kernels, peak);
criterion_main!(benches);
