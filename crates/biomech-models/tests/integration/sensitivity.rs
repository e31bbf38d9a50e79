//! Sensitivities of the pendulum's optimal swing (the built-in model, its
//! exact Jacobians and second derivatives) with respect to x0, the cost's
//! weights and target, and the model's parameter table (by central
//! differences of the dynamics, `table_parameters`), against central
//! differences of full re-solves; the JVP and the VJP against each other.

use biomech_models::sensitivity::table_parameters;
use biomech_models::{Integrator, Pendulum, PendulumParams, PendulumSwingUp};
use ilqr_core::sensitivity::{Parameters, Sensitivity};
use ilqr_core::{solve, Method, ModelError, Options, Solution};

use crate::common::Rng;

fn setup() -> PendulumSwingUp {
    PendulumSwingUp {
        x0: [2.0, -0.5],
        horizon: 80,
        r: 1e-3,
        terminal_weights: [2.0, 0.5],
        target: [0.1, 0.0],
        ..Default::default()
    }
}

/// Tight tolerances, and DDP (Newton's convergence, where ILQR's is
/// linear): the re-solves' differences need solutions exact to rounding.
/// (The chain's sensitivity tests share it.)
pub(crate) fn options() -> Options {
    Options {
        method: Method::Ddp,
        cost_tol: 1e-15,
        grad_tol: 1e-13,
        max_iter: 1000,
        ..Options::default()
    }
}

/// The parameters, flat: x0 (2), R (1), Qf (2 × 2), x_target (2), then the
/// model's table (mass, length, gravity, friction).
fn params(s: &PendulumSwingUp) -> Vec<f64> {
    let p = &s.params;
    let w = s.terminal_weights;
    vec![
        s.x0[0],
        s.x0[1],
        s.r,
        w[0],
        0.0,
        0.0,
        w[1],
        s.target[0],
        s.target[1],
        p.mass,
        p.length,
        p.gravity,
        p.friction,
    ]
}

const NAMES: [&str; 13] = [
    "x0[0]",
    "x0[1]",
    "R",
    "Qf[0,0]",
    "Qf[0,1]",
    "Qf[1,0]",
    "Qf[1,1]",
    "x_target[0]",
    "x_target[1]",
    "mass",
    "length",
    "gravity",
    "friction",
];

/// The problem of the parameters `p` (an off-diagonal terminal weight
/// included: the mean of entries (0, 1) and (1, 0)), solved from `warm`.
fn solve_at(p: &[f64], warm: Option<&[f64]>) -> Solution {
    let mut s = setup();
    s.x0 = [p[0], p[1]];
    s.r = p[2];
    s.target = [p[7], p[8]];
    s.params = PendulumParams {
        mass: p[9],
        length: p[10],
        gravity: p[11],
        friction: p[12],
    };
    let problem = s.problem().unwrap();
    let off = 0.5 * (p[4] + p[5]);
    let cost = ilqr_core::QuadraticCost::new(
        vec![0.0; 4],
        vec![p[2]],
        vec![p[3], off, off, p[6]],
        s.target.to_vec(),
        s.dt,
    )
    .unwrap();
    let problem =
        ilqr_core::Problem::new(problem.dynamics, cost, s.x0.to_vec(), s.horizon).unwrap();
    let sol = solve(&problem, warm, &options()).unwrap();
    assert!(sol.status.is_converged(), "{:?}", sol.status);
    sol
}

/// The library's JVPs of every parameter (columns: dz, dJ*) and its VJP
/// for `z_bar`, `cost_bar`, in the order of [`params`].
fn library(z_bar: &[f64], cost_bar: f64) -> (Vec<(Vec<f64>, f64)>, Vec<f64>) {
    let s = setup();
    let problem = s.problem().unwrap();
    let sol = solve(&problem, None, &options()).unwrap();
    assert!(sol.status.is_converged(), "{:?}", sol.status);
    let sens = Sensitivity::new(&problem, &sol).unwrap();
    let table = table_parameters(&PendulumParams::FIELDS, &s.params, |p| {
        let model = Pendulum::new(*p).map_err(ModelError::from)?;
        Integrator::Euler.discretize(model, s.dt, 1)
    })
    .unwrap();
    let split = (s.horizon + 1) * 2;
    let adjoint = sens
        .vjp(Some(&z_bar[..split]), Some(&z_bar[split..]), cost_bar)
        .unwrap();
    // the cost's blocks: Q (4), R (1), Qf (4), x_target (2)
    let cost_grad = sens.gradient(&problem.cost, &adjoint).unwrap();
    let mut grad = adjoint.x0().to_vec();
    grad.extend_from_slice(&cost_grad[4..]);
    grad.extend(sens.gradient(&table, &adjoint).unwrap());
    let mut columns = Vec::new();
    for j in 0..NAMES.len() {
        let mut terms = sens.tangent_terms();
        if j < 2 {
            terms.dx0[j] = 1.0;
        } else if j < 9 {
            let mut dp = vec![0.0; 11];
            dp[4 + (j - 2)] = 1.0;
            problem.cost.jvp(&sens, &dp, &mut terms).unwrap();
        } else {
            let mut dp = vec![0.0; 4];
            dp[j - 9] = 1.0;
            table.jvp(&sens, &dp, &mut terms).unwrap();
        }
        let t = sens.jvp(&terms).unwrap();
        let mut dz = t.dx;
        dz.extend(t.du);
        columns.push((dz, t.cost));
    }
    (columns, grad)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |s, x| s.max(x.abs()))
}

#[test]
fn pendulum_derivatives_equal_central_differences_of_re_solves() {
    let s = setup();
    let n_z = (s.horizon + 1) * 2 + s.horizon;
    let mut rng = Rng(11);
    let z_bar: Vec<f64> = (0..n_z).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let cost_bar = 0.4;
    let (columns, grad) = library(&z_bar, cost_bar);
    let p = params(&s);
    let nominal = solve_at(&p, None);
    let mut worst: (f64, f64, f64) = (0.0, 0.0, 0.0);
    for j in 0..NAMES.len() {
        // off-diagonal Qf: both entries move, the direction (E_01 + E_10) / 2
        let mut v = vec![0.0; p.len()];
        match j {
            4 | 5 => {
                v[4] = 0.5;
                v[5] = 0.5;
            }
            _ => v[j] = 1.0,
        }
        let h = 1e-4 * if p[j] == 0.0 { 1.0 } else { p[j].abs() };
        let at = |sign: f64| {
            let ps: Vec<f64> = p.iter().zip(&v).map(|(p, v)| p + sign * h * v).collect();
            solve_at(&ps, Some(&nominal.controls))
        };
        let (plus, minus) = (at(1.0), at(-1.0));
        let z = |s: &Solution| {
            let mut z = s.states.clone();
            z.extend_from_slice(&s.controls);
            z
        };
        let fd: Vec<f64> = z(&plus)
            .iter()
            .zip(&z(&minus))
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        let fd_cost = (plus.cost - minus.cost) / (2.0 * h);
        // the JVP of a symmetric off-diagonal direction: the mean of its two columns
        let (dz, dcost) = match j {
            4 | 5 => {
                let (a, b) = (&columns[4], &columns[5]);
                let dz: Vec<f64> = a.0.iter().zip(&b.0).map(|(x, y)| 0.5 * (x + y)).collect();
                (dz, 0.5 * (a.1 + b.1))
            }
            _ => columns[j].clone(),
        };
        let scale = max_abs(&fd).max(1e-8);
        let err = dz
            .iter()
            .zip(&fd)
            .fold(0.0f64, |s, (a, b)| s.max((a - b).abs()))
            / scale;
        let cost_err = (dcost - fd_cost).abs() / fd_cost.abs().max(1e-8);
        let vjp_j: f64 = grad.iter().zip(&v).map(|(g, v)| g * v).sum();
        let fd_j: f64 = z_bar.iter().zip(&fd).map(|(a, b)| a * b).sum::<f64>() + cost_bar * fd_cost;
        let vjp_err = (vjp_j - fd_j).abs() / fd_j.abs().max(scale);
        println!(
            "{}: JVP {err:.1e}, dJ* {cost_err:.1e}, VJP {vjp_err:.1e} (|dz| {scale:.2e})",
            NAMES[j]
        );
        worst = (
            worst.0.max(err),
            worst.1.max(cost_err),
            worst.2.max(vjp_err),
        );
        assert!(err < 1e-6, "{}: JVP relative error {err:e}", NAMES[j]);
        assert!(cost_err < 1e-6, "{}: dJ* {dcost} vs {fd_cost}", NAMES[j]);
        assert!(vjp_err < 1e-6, "{}: VJP {vjp_j} vs {fd_j}", NAMES[j]);
    }
    println!(
        "worst: JVP {:.1e}, dJ* {:.1e}, VJP {:.1e}",
        worst.0, worst.1, worst.2
    );
}

#[test]
fn pendulum_jvp_and_vjp_are_adjoint() {
    let s = setup();
    let n_z = (s.horizon + 1) * 2 + s.horizon;
    let mut rng = Rng(12);
    let z_bar: Vec<f64> = (0..n_z).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let cost_bar = -0.8;
    let (columns, grad) = library(&z_bar, cost_bar);
    for (j, (dz, dcost)) in columns.iter().enumerate() {
        let lhs: f64 = z_bar.iter().zip(dz).map(|(a, b)| a * b).sum::<f64>() + cost_bar * dcost;
        // the table's JVP and VJP difference the dynamics differently
        // (a step along the tangent, a step per parameter)
        let tol = if j < 9 { 1e-10 } else { 1e-7 };
        assert!(
            (lhs - grad[j]).abs() < tol * lhs.abs().max(1.0),
            "{}: ⟨z̄, J e⟩ = {lhs}, (Jᵀ z̄)_j = {}",
            NAMES[j],
            grad[j]
        );
    }
}
