//! Solves of random models from data claim only what holds: for seeded
//! random model files (1–3 segments, 1–7 muscles spanning one or two joints,
//! cosine or polynomial moment arms, either length form, both curve
//! families) and random reach targets, ILQR and DDP never end above their
//! initial cost, keep the controls in [0, 1], and a converged status passes
//! an independent check: the projected gradient of the total cost with
//! respect to the controls, by central finite differences of rollouts, is
//! below 1e-3 of its value at the start.

use biomech_models::reach::{ChainReach, Target};
use biomech_models::ModelFile;
use ilqr::core::{solve, Method, Options};

/// A small deterministic generator (splitmix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// A random model file's JSON and its joint count.
fn random_file(rng: &mut Rng) -> (String, usize) {
    let k = 1 + rng.below(3);
    let segments: Vec<String> = (0..k)
        .map(|_| {
            let (mass, length) = (rng.uniform(0.5, 2.5), rng.uniform(0.2, 0.4));
            let com = rng.uniform(0.35, 0.55) * length;
            let inertia = mass * com * com + rng.uniform(0.005, 0.04);
            format!(r#"{{"mass": {mass}, "length": {length}, "com": {com}, "inertia": {inertia}}}"#)
        })
        .collect();
    let viscosity: Vec<String> = (0..k)
        .map(|i| {
            let row: Vec<String> = (0..k)
                .map(|j| if i == j { "0.05" } else { "0.0" }.to_string())
                .collect();
            format!("[{}]", row.join(", "))
        })
        .collect();
    let p = 1 + rng.below(7);
    let muscles: Vec<String> = (0..p)
        .map(|i| {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            let first = rng.below(k);
            let mut joints = vec![first];
            if first + 1 < k && rng.uniform(0.0, 1.0) < 0.4 {
                joints.push(first + 1);
            }
            let arms: Vec<String> = joints
                .iter()
                .map(|j| {
                    let a = sign * rng.uniform(0.015, 0.035);
                    if rng.uniform(0.0, 1.0) < 0.3 {
                        let p1 = rng.uniform(-0.003, 0.003);
                        let p2 = rng.uniform(-0.001, 0.001);
                        format!(r#"{{"joint": {j}, "polynomial": [{a}, {p1}, {p2}]}}"#)
                    } else {
                        let b = sign * rng.uniform(-0.008, 0.008);
                        let c = rng.uniform(0.0, 2.0);
                        format!(r#"{{"joint": {j}, "a": {a}, "b": {b}, "c": {c}}}"#)
                    }
                })
                .collect();
            let (short, long) = (rng.uniform(0.65, 0.8), rng.uniform(1.1, 1.2));
            let (at_min, at_max) = if sign > 0.0 {
                (long, short)
            } else {
                (short, long)
            };
            let force = rng.uniform(150.0, 600.0);
            format!(
                r#"{{"name": "m{i}", "moment_arms": [{}], "max_force": {force},
                     "length_at_min": {at_min}, "length_at_max": {at_max}}}"#,
                arms.join(", ")
            )
        })
        .collect();
    let curves = if rng.uniform(0.0, 1.0) < 0.5 {
        "paper"
    } else {
        "degroote"
    };
    let json = format!(
        r#"{{"segments": [{}], "viscosity": [{}], "joint_range": [{}],
             "curves": "{curves}", "muscles": [{}]}}"#,
        segments.join(", "),
        viscosity.join(", "),
        vec!["[0.0, 2.5]"; k].join(", "),
        muscles.join(", ")
    );
    (json, k)
}

/// `‖P(u − ∇J) − u‖∞` with `∇J` by central differences of rollouts, the
/// controls' box [0, 1].
fn projected_gradient<D, C>(p: &ilqr::core::Problem<D, C>, us: &[f64]) -> f64
where
    D: ilqr::core::Dynamics,
    C: ilqr::core::Cost,
{
    let h = 1e-6;
    let mut u = us.to_vec();
    let mut worst = 0.0f64;
    for i in 0..u.len() {
        let ui = u[i];
        u[i] = ui + h;
        let plus = p.rollout(&u).map(|r| r.cost).unwrap_or(f64::NAN);
        u[i] = ui - h;
        let minus = p.rollout(&u).map(|r| r.cost).unwrap_or(f64::NAN);
        u[i] = ui;
        let g = (plus - minus) / (2.0 * h);
        let step = (ui - g).clamp(0.0, 1.0) - ui;
        worst = worst.max(step.abs());
    }
    worst
}

#[test]
fn random_models_from_data_claim_only_what_holds() {
    let mut rng = Rng(20261214);
    let (mut solves, mut converged) = (0, 0);
    for case in 0..16 {
        let (json, k) = random_file(&mut rng);
        let model = ModelFile::from_json(&json).unwrap().build().unwrap();
        let theta0: Vec<f64> = (0..k).map(|_| rng.uniform(0.4, 1.6)).collect();
        let target: Vec<f64> = theta0.iter().map(|t| t + rng.uniform(-0.4, 0.4)).collect();
        let setup = ChainReach {
            horizon: 30,
            ..ChainReach::new(model, theta0, Target::Angles(target))
        };
        let problem = setup.problem().unwrap();
        let u0 = setup.initial_controls();
        let start = problem.rollout(&u0).unwrap().cost;
        let g0 = projected_gradient(&problem, &u0);
        for method in [Method::Ilqr, Method::Ddp] {
            let options = Options {
                method,
                max_iter: 300,
                ..Options::default()
            };
            let sol = solve(&problem, Some(&u0), &options).unwrap();
            solves += 1;
            let name = method.name();
            assert!(
                sol.cost <= start,
                "case {case} {name}: {:e} above {start:e}",
                sol.cost
            );
            assert!(sol.controls.iter().all(|u| (0.0..=1.0).contains(u)));
            if sol.status.is_converged() {
                converged += 1;
                let g = projected_gradient(&problem, &sol.controls);
                assert!(
                    g <= 1e-3 * g0,
                    "case {case} {name}: {:?} with the projected gradient at {g:e} of {g0:e}\n{json}",
                    sol.status
                );
            }
        }
    }
    println!("{solves} solves, {converged} converged");
    assert!(converged >= solves / 2, "{converged} of {solves}");
}
