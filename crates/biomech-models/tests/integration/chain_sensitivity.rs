//! Sensitivities of hand reaches of chain models from data: the hand cost's
//! parameters (exact, `HandCost`'s `Parameters`) and the chain's physical
//! parameters (central differences of the model rebuilt from perturbed
//! values, `chain_parameters`) against differences of full DDP re-solves;
//! the JVP and the VJP against each other; the rebuilt model is the file's.

use biomech_models::reach::HandCost;
use biomech_models::sensitivity::{chain_model, chain_parameters};
use biomech_models::{Integrator, Model, ModelFile};
use ilqr_core::sensitivity::{Parameters, Sensitivity};
use ilqr_core::{solve, Bounds, ContinuousDynamics, Dynamics, Problem, Solution};

use crate::common::Rng;
use crate::sensitivity::options;

/// A 2-segment torque chain (the paper's arm's numbers, coupled viscosity).
const TWO_SEGMENTS: &str = r#"{
  "segments": [{"mass": 1.9, "length": 0.3, "com": 0.16, "inertia": 0.06},
               {"mass": 1.1, "length": 0.33, "com": 0.16, "inertia": 0.045}],
  "viscosity": [[0.05, 0.02], [0.02, 0.05]],
  "joint_range": [[-1.0, 3.0], [0.0, 3.0]]}"#;

/// A 3-segment torque chain with a full viscosity matrix.
const THREE_SEGMENTS: &str = r#"{
  "segments": [{"mass": 1.9, "length": 0.3, "com": 0.16, "inertia": 0.06},
               {"mass": 1.1, "length": 0.33, "com": 0.16, "inertia": 0.045},
               {"mass": 0.5, "length": 0.18, "com": 0.07, "inertia": 0.0035}],
  "viscosity": [[0.05, 0.02, 0.0], [0.02, 0.05, 0.01], [0.0, 0.01, 0.03]],
  "joint_range": [[-1.0, 3.0], [0.0, 3.0], [-1.2, 1.2]]}"#;

/// A reach's settings: the model file, the hand cost's parameters, the
/// discretisation.
#[derive(Clone)]
struct Reach {
    file: ModelFile,
    theta0: Vec<f64>,
    /// `target` (2), `hand_weight`, `terminal_velocity_weight`, `r`,
    /// `lengths` (k): the hand cost's blocks.
    cost: Vec<f64>,
    dt: f64,
    horizon: usize,
    integrator: Integrator,
}

impl Reach {
    /// A hand reach of a torque chain from rest at `theta0`, RK4.
    fn torque(text: &str, theta0: Vec<f64>) -> Self {
        let file = ModelFile::from_json(text).unwrap();
        let lengths: Vec<f64> = file.segments.iter().map(|s| s.length).collect();
        let mut cost = vec![0.15, 0.5, 100.0, 0.3, 0.05];
        cost.extend(lengths);
        Self {
            file,
            theta0,
            cost,
            dt: 0.01,
            horizon: 60,
            integrator: Integrator::Rk4,
        }
    }

    fn model(&self) -> Model {
        self.file.build().unwrap()
    }

    fn problem(&self) -> Problem<ilqr_core::Discretized<Model>, HandCost> {
        let model = self.model();
        let (n, m, k) = (model.state_dim(), model.control_dim(), model.joints());
        let c = &self.cost;
        let cost =
            HandCost::new(c[5..].to_vec(), [c[0], c[1]], c[2], c[3], c[4], self.dt, n).unwrap();
        let dynamics = self
            .integrator
            .discretize(model.clone(), self.dt, k)
            .unwrap();
        let mut x0 = vec![0.0; n];
        x0[..k].copy_from_slice(&self.theta0);
        let problem = Problem::new(dynamics, cost, x0, self.horizon).unwrap();
        if matches!(model, Model::Muscles(_)) {
            let bounds = Bounds::new(vec![0.0; m], vec![1.0; m]).unwrap();
            problem.with_bounds(bounds).unwrap()
        } else {
            problem
        }
    }

    /// A converged DDP solve from `warm` (or constant controls).
    fn solve(&self, warm: Option<&[f64]>) -> Solution {
        let problem = self.problem();
        let start = vec![0.05; self.horizon * problem.control_dim()];
        let sol = solve(&problem, Some(warm.unwrap_or(&start)), &options()).unwrap();
        assert!(sol.status.is_converged(), "{:?}", sol.status);
        sol
    }
}

/// How a parameter moves a reach: sets its value.
type Setter = Box<dyn Fn(&mut Reach, f64)>;

/// A parameter the tests move: its name, and how it moves a reach.
struct Param {
    name: String,
    value: f64,
    set: Setter,
    /// Its index in the hand cost's vector, or in the chain's.
    index: Index,
}

#[derive(Clone, Copy)]
enum Index {
    Cost(usize),
    Chain(usize),
}

/// The hand cost's parameters and the torque chain's (every one: mass,
/// length, com, inertia, viscosity, in `chain_parameters`' order).
fn torque_params(reach: &Reach) -> Vec<Param> {
    let mut out = Vec::new();
    let names = [
        "target[0]",
        "target[1]",
        "hand_weight",
        "terminal_velocity_weight",
        "r",
    ];
    let k = reach.file.segments.len();
    for j in 0..5 + k {
        let name = match names.get(j) {
            Some(n) => n.to_string(),
            None => format!("lengths[{}]", j - 5),
        };
        out.push(Param {
            name,
            value: reach.cost[j],
            set: Box::new(move |r, v| r.cost[j] = v),
            index: Index::Cost(j),
        });
    }
    let mut at = 0;
    for field in ["mass", "length", "com", "inertia"] {
        for i in 0..k {
            let s = reach.file.segments[i];
            let value = match field {
                "mass" => s.mass,
                "length" => s.length,
                "com" => s.com,
                _ => s.inertia,
            };
            out.push(Param {
                name: format!("{field}[{i}]"),
                value,
                set: Box::new(move |r, v| {
                    let s = &mut r.file.segments[i];
                    match field {
                        "mass" => s.mass = v,
                        "length" => s.length = v,
                        "com" => s.com = v,
                        _ => s.inertia = v,
                    }
                }),
                index: Index::Chain(at),
            });
            at += 1;
        }
    }
    let viscosity = reach.file.viscosity.clone().unwrap();
    for (i, row) in viscosity.iter().enumerate().take(k) {
        for (j, &value) in row.iter().enumerate().take(k) {
            out.push(Param {
                name: format!("viscosity[{i}, {j}]"),
                value,
                set: Box::new(move |r, v| r.file.viscosity.as_mut().unwrap()[i][j] = v),
                index: Index::Chain(at),
            });
            at += 1;
        }
    }
    out
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |s, x| s.max(x.abs()))
}

fn z(s: &Solution) -> Vec<f64> {
    let mut z = s.states.clone();
    z.extend_from_slice(&s.controls);
    z
}

/// The worst relative errors of the JVPs (dz in the 2-norm, dJ*), the
/// VJP (for random weights) of `params` against differences of re-solves at
/// the relative step `step`, each checked to `tol`, and of the JVP–VJP
/// adjointness, checked to `adjoint_tol`. A parameter the dynamics do not read
/// (the proximal segment's mass and centre of mass, the last one's length)
/// has differences of rounding only: its library derivative must be as
/// small.
fn check_against_re_solves(
    reach: &Reach,
    params: &[Param],
    step: f64,
    tol: (f64, f64, f64),
    adjoint_tol: f64,
) -> (f64, f64, f64, f64) {
    let problem = reach.problem();
    let nominal = reach.solve(None);
    let sens = Sensitivity::new(&problem, &nominal).unwrap();
    let (k, dt, integrator) = (reach.model().joints(), reach.dt, reach.integrator);
    let chain = chain_parameters(&reach.model(), |m| integrator.discretize(m, dt, k)).unwrap();
    let (n, m, big_n) = (problem.state_dim(), problem.control_dim(), reach.horizon);
    let n_z = (big_n + 1) * n + big_n * m;
    let mut rng = Rng(21);
    let z_bar: Vec<f64> = (0..n_z).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let cost_bar = 0.4;
    let split = (big_n + 1) * n;
    let adjoint = sens
        .vjp(Some(&z_bar[..split]), Some(&z_bar[split..]), cost_bar)
        .unwrap();
    let cost_grad = sens.gradient(&problem.cost, &adjoint).unwrap();
    let chain_grad = sens.gradient(&chain, &adjoint).unwrap();
    let mut worst: (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    for p in params {
        let mut terms = sens.tangent_terms();
        let grad = match p.index {
            Index::Cost(j) => {
                let mut dp = vec![0.0; reach.cost.len()];
                dp[j] = 1.0;
                problem.cost.jvp(&sens, &dp, &mut terms).unwrap();
                cost_grad[j]
            }
            Index::Chain(j) => {
                let mut dp = vec![0.0; chain.params().len()];
                dp[j] = 1.0;
                assert_eq!(chain.params()[j], p.value, "{}", p.name);
                chain.jvp(&sens, &dp, &mut terms).unwrap();
                chain_grad[j]
            }
        };
        let t = sens.jvp(&terms).unwrap();
        let mut dz = t.dx;
        dz.extend(t.du);
        // the five-point stencil (error O(h⁴)) at three steps, large enough
        // that the re-solves' own precision (a solve stopped by its cost
        // test has controls to about sqrt(ε N) relative) does not dominate;
        // their median, entry by entry, is robust to a re-solve that
        // stopped early
        let difference = |step: f64| -> Vec<f64> {
            let h = step * if p.value == 0.0 { 1.0 } else { p.value.abs() };
            let at = |steps: f64| {
                let mut r = reach.clone();
                (p.set)(&mut r, p.value + steps * h);
                let s = r.solve(Some(&nominal.controls));
                let mut z = z(&s);
                z.push(s.cost);
                z
            };
            let (p1, m1, p2, m2) = (at(1.0), at(-1.0), at(2.0), at(-2.0));
            (0..p1.len())
                .map(|i| (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h))
                .collect()
        };
        let refs = [
            difference(step),
            difference(1.5 * step),
            difference(2.0 * step),
        ];
        let mut fd: Vec<f64> = (0..refs[0].len())
            .map(|i| {
                let mut v = [refs[0][i], refs[1][i], refs[2][i]];
                v.sort_by(f64::total_cmp);
                v[1]
            })
            .collect();
        let fd_cost = fd.pop().unwrap_or(0.0);
        let scale = max_abs(&fd).max(1e-8);
        let fd_j: f64 = z_bar.iter().zip(&fd).map(|(a, b)| a * b).sum::<f64>() + cost_bar * fd_cost;
        if max_abs(&fd) < 1e-7 && fd_cost.abs() < 1e-9 {
            // a parameter the dynamics do not read (the proximal segment's
            // mass, the last one's length): both are rounding
            println!(
                "{}: no effect (|dz| {scale:.1e}, library {:.1e})",
                p.name,
                max_abs(&dz)
            );
            assert!(max_abs(&dz) < 1e-7 && t.cost.abs() < 1e-9, "{}", p.name);
            assert!(
                (grad - fd_j).abs() < 1e-6,
                "{}: VJP {grad} vs {fd_j}",
                p.name
            );
            continue;
        }
        let err_inf = dz
            .iter()
            .zip(&fd)
            .fold(0.0f64, |s, (a, b)| s.max((a - b).abs()))
            / scale;
        let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
        let err = norm(&mut dz.iter().zip(&fd).map(|(a, b)| a - b))
            / norm(&mut fd.iter().copied()).max(1e-8);
        let cost_err = (t.cost - fd_cost).abs() / fd_cost.abs().max(1e-8);
        let vjp_err = (grad - fd_j).abs() / fd_j.abs().max(scale);
        println!(
            "{}: JVP {err:.1e} (∞-norm {err_inf:.1e}), dJ* {cost_err:.1e}, VJP {vjp_err:.1e} (|dz| {scale:.2e})",
            p.name
        );
        (worst.0, worst.1, worst.2) = (
            worst.0.max(err),
            worst.1.max(cost_err),
            worst.2.max(vjp_err),
        );
        assert!(err < tol.0, "{}: JVP relative error {err:e}", p.name);
        assert!(cost_err < tol.1, "{}: dJ* {} vs {fd_cost}", p.name, t.cost);
        assert!(vjp_err < tol.2, "{}: VJP {grad} vs {fd_j}", p.name);
        // the same JVP against the VJP: ⟨z̄, J e_j⟩ + J̄ dJ* = (Jᵀ z̄)_j
        let lhs: f64 = z_bar.iter().zip(&dz).map(|(a, b)| a * b).sum::<f64>() + cost_bar * t.cost;
        worst.3 = worst.3.max((lhs - grad).abs() / lhs.abs().max(1.0));
        assert!(
            (lhs - grad).abs() <= adjoint_tol * lhs.abs().max(1.0),
            "{}: ⟨z̄, J e⟩ = {lhs}, (Jᵀ z̄)_j = {grad}",
            p.name
        );
    }
    println!(
        "worst: JVP {:.1e}, dJ* {:.1e}, VJP {:.1e}, JVP–VJP {:.1e}",
        worst.0, worst.1, worst.2, worst.3
    );
    worst
}

/// Every parameter of the hand cost and of a 2-segment chain. (A
/// 3-segment arm is redundant for a hand target: only the effort fixes its
/// null space, where its re-solves are too imprecise for differences to
/// 1e-6.)
#[test]
fn a_hand_reach_of_a_torque_chain_by_its_cost_and_chain_parameters_equals_re_solves() {
    let reach = Reach::torque(TWO_SEGMENTS, vec![0.3, 1.2]);
    let params = torque_params(&reach);
    // the effort keeps the hand from the target: every parameter of the
    // cost matters
    let sol = reach.solve(None);
    assert!(sol.cost > 1e-3, "{}", sol.cost);
    let worst = check_against_re_solves(&reach, &params, 1e-3, (1e-6, 1e-6, 1e-6), 5e-7);
    assert!(worst.0 > 0.0);
}

#[test]
fn the_hand_costs_jvp_and_vjp_are_exactly_adjoint() {
    let reach = Reach::torque(THREE_SEGMENTS, vec![0.3, 1.2, 0.2]);
    let problem = reach.problem();
    let sol = reach.solve(None);
    let sens = Sensitivity::new(&problem, &sol).unwrap();
    let (n, m, big_n) = (problem.state_dim(), problem.control_dim(), reach.horizon);
    let mut rng = Rng(22);
    let x_bar: Vec<f64> = (0..(big_n + 1) * n)
        .map(|_| rng.uniform(-1.0, 1.0))
        .collect();
    let u_bar: Vec<f64> = (0..big_n * m).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let adjoint = sens.vjp(Some(&x_bar), Some(&u_bar), -0.7).unwrap();
    let grad = sens.gradient(&problem.cost, &adjoint).unwrap();
    let dp: Vec<f64> = (0..grad.len()).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let mut terms = sens.tangent_terms();
    problem.cost.jvp(&sens, &dp, &mut terms).unwrap();
    let t = sens.jvp(&terms).unwrap();
    let lhs = x_bar.iter().zip(&t.dx).map(|(a, b)| a * b).sum::<f64>()
        + u_bar.iter().zip(&t.du).map(|(a, b)| a * b).sum::<f64>()
        - 0.7 * t.cost;
    let rhs: f64 = grad.iter().zip(&dp).map(|(a, b)| a * b).sum();
    println!(
        "⟨x̄, dx⟩ + ⟨ū, du⟩ + J̄ dJ* = {lhs}, ⟨grad, dp⟩ = {rhs}: {:.1e}",
        (lhs - rhs).abs() / lhs.abs().max(1.0)
    );
    assert!(
        (lhs - rhs).abs() < 1e-11 * lhs.abs().max(1.0),
        "{lhs} vs {rhs}"
    );
    // a wrong number of values is an error, not a panic
    assert!(problem.cost.jvp(&sens, &dp[1..], &mut terms).is_err());
    assert!(problem.cost.vjp(&sens, &adjoint, &mut [0.0; 3]).is_err());
    let mut bad = dp.clone();
    bad[2] = f64::NAN;
    assert!(problem.cost.jvp(&sens, &bad, &mut terms).is_err());
}

/// The elbow (two muscles, De Groote's curves, bounded controls) with a
/// hand target.
fn elbow() -> Reach {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let file = ModelFile::from_path(dir.join("elbow.json")).unwrap();
    let length = file.segments[0].length;
    Reach {
        file,
        theta0: vec![1.0],
        // a point 3 % inside the hand's reach, at 1.3 rad
        cost: vec![
            0.97 * length * 1.3f64.cos(),
            0.97 * length * 1.3f64.sin(),
            100.0,
            0.1,
            1.0,
            length,
        ],
        dt: 0.01,
        horizon: 60,
        integrator: Integrator::Euler,
    }
}

#[test]
fn a_muscle_chains_parameters_by_differences_equal_re_solves() {
    let reach = elbow();
    let model = reach.model();
    let chain = chain_parameters(&model, |m| Integrator::Euler.discretize(m, 0.01, 1)).unwrap();
    let names: Vec<String> = chain.blocks().into_iter().map(|b| b.name).collect();
    assert_eq!(
        names,
        [
            "mass",
            "length",
            "com",
            "inertia",
            "viscosity",
            "joint_range",
            "max_force",
            "length_at_min",
            "length_at_max",
            "moment_arms",
            "t_act",
            "t_deact",
            "max_velocity"
        ]
    );
    let params = muscle_params(&reach);
    // about half the controls on their bounds (an antagonist off): the
    // library holds them there, but a re-solve's active set moves at the
    // ends of the off intervals, where the solution is not differentiable;
    // the optimal cost's derivative is continuous there (the envelope
    // theorem)
    let sol = reach.solve(None);
    let held = sol
        .controls
        .iter()
        .filter(|u| **u == 0.0 || **u == 1.0)
        .count();
    println!("{held} of {} controls on a bound", sol.controls.len());
    check_against_re_solves(&reach, &params, 1e-3, (1e-3, 1e-5, 1e-3), 1e-6);
}

/// A few of the elbow's parameters: its inertia, muscle parameters of
/// each kind, its time constant and curves, and a hand cost's.
fn muscle_params(reach: &Reach) -> Vec<Param> {
    // where each block starts: mass 0, …, joint_range 5, max_force 7,
    // length_at_min 9, length_at_max 11, moment_arms 13, t_act 19, t_deact 20,
    // max_velocity 21
    let muscle = |field: &'static str, i: usize, index: usize| -> Param {
        let f = &reach.file.muscles[i];
        let value = match field {
            "max_force" => f.max_force.unwrap(),
            "length_at_max" => f.length_at_max.unwrap(),
            _ => f.moment_arms[0].a.unwrap(),
        };
        Param {
            name: format!("{field}[{i}]"),
            value,
            set: Box::new(move |r, v| {
                let f = &mut r.file.muscles[i];
                match field {
                    "max_force" => f.max_force = Some(v),
                    "length_at_max" => f.length_at_max = Some(v),
                    _ => f.moment_arms[0].a = Some(v),
                }
            }),
            index: Index::Chain(index),
        }
    };
    vec![
        Param {
            name: "inertia[0]".into(),
            value: reach.file.segments[0].inertia,
            set: Box::new(|r, v| r.file.segments[0].inertia = v),
            index: Index::Chain(3),
        },
        muscle("max_force", 0, 7),
        muscle("length_at_max", 1, 12),
        muscle("moment_arms", 0, 13),
        Param {
            name: "t_act".into(),
            value: reach.file.t_act.unwrap_or(0.05),
            set: Box::new(|r, v| r.file.t_act = Some(v)),
            index: Index::Chain(19),
        },
        Param {
            name: "max_velocity".into(),
            value: reach.file.max_velocity.unwrap(),
            set: Box::new(|r, v| r.file.max_velocity = Some(v)),
            index: Index::Chain(21),
        },
        Param {
            name: "target[1]".into(),
            value: reach.cost[1],
            set: Box::new(|r, v| r.cost[1] = v),
            index: Index::Cost(1),
        },
    ]
}

/// The model rebuilt from its parameters' values is the file's, whatever
/// form the file gives its muscles in (pcsa, tendon geometry, polynomial
/// arms, the paper's curves); an arm at a joint a muscle does not span is
/// added when made non-zero.
#[test]
fn the_rebuilt_chain_is_the_files() {
    let text = r#"{
      "segments": [{"mass": 1.9, "length": 0.3, "com": 0.16, "inertia": 0.06},
                   {"mass": 1.1, "length": 0.33, "com": 0.16, "inertia": 0.045}],
      "joint_range": [[-0.5, 2.5], [0.0, 2.6]],
      "muscles": [
        {"name": "shoulder", "moment_arms": [{"joint": 0, "a": 0.04, "b": -0.008, "c": 1.9}],
         "pcsa": 20, "length_at_min": 1.2, "length_at_max": 0.7},
        {"name": "biarticular", "moment_arms": [{"joint": 0, "polynomial": [0.02, 0.004]},
                                                {"joint": 1, "a": 0.025}],
         "max_force": 500, "optimal_fiber_length": 0.12, "tendon_slack_length": 0.2,
         "length_at_zero": 0.34},
        {"name": "elbow", "moment_arms": [{"joint": 1, "polynomial": [-0.02, 0.001, 0.0005]}],
         "max_force": 400, "length_at_min": 0.7, "length_at_max": 1.2}
      ],
      "tension": {"af": 0.6}, "t_act": 0.04
    }"#;
    let file = ModelFile::from_json(text).unwrap();
    let model = file.build().unwrap();
    let discrete = |m: Model| Integrator::Euler.discretize(m, 0.01, 2);
    let params = chain_parameters(&model, discrete).unwrap();
    let blocks = params.blocks();
    let shape = |name: &str| {
        blocks
            .iter()
            .find(|b| b.name == name)
            .unwrap()
            .shape
            .clone()
    };
    assert_eq!(shape("moment_arms"), [3, 2, 3]);
    assert_eq!(shape("moment_arms.polynomial"), [3, 2, 3]);
    assert_eq!(shape("joint_range"), [2, 2]);
    assert!(blocks.iter().any(|b| b.name == "tension.af"));
    let start = |name: &str| -> usize {
        let i = blocks.iter().position(|b| b.name == name).unwrap();
        blocks[..i].iter().map(|b| b.size()).sum()
    };
    let values = params.params().to_vec();
    assert_eq!(values[start("max_force")], 20.0 * 31.8);
    assert_eq!(values[start("tension.af")], 0.6);
    // muscle 1's polynomial at joint 0, padded with a zero
    let poly = start("moment_arms.polynomial") + 2 * 3; // muscle 1, joint 0
    assert_eq!(values[poly..poly + 3], [0.02, 0.004, 0.0]);
    let mut rng = Rng(23);
    let (n, m) = model.dims();
    let points: Vec<(Vec<f64>, Vec<f64>)> = (0..5)
        .map(|_| {
            let mut x: Vec<f64> = (0..n).map(|_| rng.uniform(0.05, 0.9)).collect();
            x[2] = rng.uniform(-1.0, 1.0);
            x[3] = rng.uniform(-1.0, 1.0);
            (x, (0..m).map(|_| rng.uniform(0.0, 1.0)).collect())
        })
        .collect();
    let steps = |d: &ilqr_core::Discretized<Model>| -> Vec<f64> {
        let mut out = Vec::new();
        for (x, u) in &points {
            let mut f = vec![0.0; n];
            d.step(x, u, 0, &mut f).unwrap();
            out.extend(f);
        }
        out
    };
    let file_steps = steps(&discrete(model.clone()).unwrap());
    let rebuilt = |p: &[f64]| discrete(chain_model(&model, p).unwrap()).unwrap();
    // the values given back: the same model, bit for bit
    if let (Model::Muscles(a), Model::Muscles(b)) = (&model, &chain_model(&model, &values).unwrap())
    {
        assert_eq!(a.params(), b.params());
    }
    assert_eq!(steps(&rebuilt(&values)), file_steps);
    // the elbow muscle's arm at joint 0 (which it does not span) made
    // non-zero: the model of the file that lists that arm
    let mut changed = values.clone();
    changed[start("moment_arms") + (2 * 2) * 3] = 0.01;
    let mut with_arm = file.clone();
    let mut arm = with_arm.muscles[2].moment_arms[0].clone();
    (arm.joint, arm.a, arm.polynomial) = (0, Some(0.01), None);
    with_arm.muscles[2].moment_arms.push(arm);
    let listed = discrete(with_arm.build().unwrap()).unwrap();
    assert_eq!(steps(&rebuilt(&changed)), steps(&listed));
    assert_ne!(steps(&listed), file_steps);
    // a polynomial's higher coefficient made non-zero: the longer
    // polynomial (the muscle's lengths held at the values its geometry gave)
    let mut changed = values.clone();
    changed[start("moment_arms.polynomial") + 2 * 3 + 2] = 1e-4; // muscle 1, joint 0, p_2
    let mut longer = file.clone();
    let f = &mut longer.muscles[1];
    f.moment_arms[0].polynomial = Some(vec![0.02, 0.004, 1e-4]);
    (
        f.optimal_fiber_length,
        f.tendon_slack_length,
        f.length_at_zero,
    ) = (None, None, None);
    f.length_at_min = Some(values[start("length_at_min") + 1]);
    f.length_at_max = Some(values[start("length_at_max") + 1]);
    let longer = discrete(longer.build().unwrap()).unwrap();
    assert_eq!(steps(&rebuilt(&changed)), steps(&longer));
    // the wrong number of values is an error
    assert!(chain_model(&model, &values[1..]).is_err());
}
