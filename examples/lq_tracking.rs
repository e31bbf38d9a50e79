//! An LQ tracking problem solved directly with `ilqr_core::lq`: a cart (a
//! double integrator, 10 ms steps) following a sine reference for 2 s,
//! `½ Σ (x − r_k)ᵀ Q (x − r_k) + ½ ρ u²`, the reference entering as the
//! linear terms `q_k = −Q r_k`.
//!
//! 1. Unbounded, one [`lq::solve`] is the optimum; its value function
//!    predicts the cost from any other start, and its feedback policy
//!    achieves it.
//! 2. With the force bounded, solves around the last controls (the box
//!    relative to them) with a halving step, as ILQR iterates, from the
//!    unbounded optimum clipped into the box, settle which bounds are
//!    active. (`ilqr_core::solve` does this for any problem, with
//!    regularisation and the stopping rule.)
//!
//! `cargo run --release --example lq_tracking`

use ilqr::core::lq::{self, ControlBox, Lq, Policy, ValueFunction, Workspace};

const N: usize = 200;
const DT: f64 = 0.01;
const W_POS: f64 = 100.0;
const W_VEL: f64 = 0.1;
const RHO: f64 = 1e-4;

fn main() -> Result<(), ilqr::core::Error> {
    let (n, m) = (2, 1);
    let a = [1.0, DT, 0.0, 1.0].repeat(N);
    let b = [0.5 * DT * DT, DT].repeat(N);
    let lxx = [W_POS, 0.0, 0.0, W_VEL].repeat(N + 1);
    let luu = vec![RHO; N];
    // the reference: position sin(2π t), velocity 2π cos(2π t)
    let tau = std::f64::consts::TAU;
    let reference: Vec<[f64; 2]> = (0..=N)
        .map(|k| {
            let t = k as f64 * DT;
            [(tau * t).sin(), tau * (tau * t).cos()]
        })
        .collect();
    let lx: Vec<f64> = reference
        .iter()
        .flat_map(|r| [-W_POS * r[0], -W_VEL * r[1]])
        .collect();
    // ½ rᵀ Q r summed: the constant the linear terms leave out
    let constant: f64 = reference
        .iter()
        .map(|r| 0.5 * (W_POS * r[0] * r[0] + W_VEL * r[1] * r[1]))
        .sum();
    let x0 = [0.0, tau];

    // 1. unbounded
    let problem = Lq::new(n, m, N, &a, &b, &lxx, &luu).with_linear(Some(&lx), None);
    let sol = lq::solve(&problem, &x0)?;
    let peak = sol.du.iter().fold(0.0f64, |s, u| s.max(u.abs()));
    let worst = (0..=N)
        .map(|k| (sol.dx[k * n] - reference[k][0]).abs())
        .fold(0.0f64, f64::max);
    println!(
        "unbounded: cost {:.6}, largest force {peak:.2}, largest tracking error {worst:.2e} m",
        sol.cost + constant
    );
    // from a start 10 cm off, the policy's rollout costs what V_0 predicts
    let off = [0.1, tau];
    let (mut dx, mut du) = (vec![0.0; (N + 1) * n], vec![0.0; N * m]);
    lq::rollout(&problem, &sol.policy, 1.0, &off, &mut dx, &mut du)?;
    println!(
        "from x0 = {off:?}: cost {:.6}, predicted by the value function {:.6}; gain at t = 0 {:?}",
        problem.cost(&dx, &du)? + constant,
        sol.value.value(0, &off) + constant,
        sol.policy.gain(0)
    );

    // 2. |u| ≤ 36: solves around the last controls, ILQR's way
    let u_max = 36.0;
    let (mut ws, mut policy, mut value) = (
        Workspace::new(n, m),
        Policy::new(n, m, N),
        ValueFunction::new(n, N),
    );
    // from the unbounded optimum clipped into the box
    let mut us: Vec<f64> = sol.du.iter().map(|u| u.clamp(-u_max, u_max)).collect();
    let mut xs = states(&a, &b, &x0, &us);
    let mut cost = problem.cost(&xs, &us)?;
    for iteration in 1..=50 {
        // the deviations' problem: the cost's gradient as its linear terms,
        // the box around the nominal controls
        let gx: Vec<f64> = (0..=N)
            .flat_map(|k| {
                [
                    W_POS * xs[k * n] + lx[k * n],
                    W_VEL * xs[k * n + 1] + lx[k * n + 1],
                ]
            })
            .collect();
        let gu: Vec<f64> = us.iter().map(|u| RHO * u).collect();
        let bounds = ControlBox {
            lower: &[-u_max],
            upper: &[u_max],
            offset: Some(&us),
        };
        let around = Lq::new(n, m, N, &a, &b, &lxx, &luu)
            .with_linear(Some(&gx), Some(&gu))
            .with_bounds(bounds);
        let expected = lq::backward_pass(&around, 0.0, &mut ws, &mut policy, &mut value)?;
        if expected.reduction(1.0) <= 1e-12 * cost.abs() {
            let on_bound = us.iter().filter(|u| u.abs() == u_max).count();
            println!(
                "bounded: converged after {iteration} solves, cost {:.6}, {on_bound} of {N} forces on a bound",
                cost + constant
            );
            break;
        }
        // the largest step α = 1, ½, ¼, … that lowers the cost
        let mut alpha = 1.0;
        loop {
            lq::rollout(&around, &policy, alpha, &[0.0; 2], &mut dx, &mut du)?;
            let trial: Vec<f64> = us.iter().zip(&du).map(|(u, d)| u + d).collect();
            let trial_xs = states(&a, &b, &x0, &trial);
            let trial_cost = problem.cost(&trial_xs, &trial)?;
            if trial_cost < cost || alpha < 1e-6 {
                (us, xs, cost) = (trial, trial_xs, trial_cost);
                break;
            }
            alpha *= 0.5;
        }
        println!(
            "bounded, solve {iteration}: step {alpha}, cost {:.6}",
            cost + constant
        );
    }
    Ok(())
}

/// The states of `x_{k+1} = A x_k + B u_k` from `x0`.
fn states(a: &[f64], b: &[f64], x0: &[f64], us: &[f64]) -> Vec<f64> {
    let mut xs = x0.to_vec();
    for k in 0..N {
        let (ak, bk, x) = (&a[k * 4..], &b[k * 2..], [xs[2 * k], xs[2 * k + 1]]);
        xs.push(ak[0] * x[0] + ak[1] * x[1] + bk[0] * us[k]);
        xs.push(ak[2] * x[0] + ak[3] * x[1] + bk[1] * us[k]);
    }
    xs
}
