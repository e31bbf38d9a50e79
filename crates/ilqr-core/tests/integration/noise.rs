//! Noise models: the additive model reproduces its covariance, the exact
//! control derivatives match the finite-difference default, bad models are
//! named, and a problem checks its noise's dimensions.

use crate::common;

use common::{random_psd, Rng};
use ilqr_core::{
    AdditiveNoise, Error, LinearDynamics, ModelResult, Noise, Problem, QuadraticCost,
    SignalDependentNoise,
};

/// Uses the trait's finite-difference `directions_du`.
struct ByDifferences<'a>(&'a dyn Noise);
impl Noise for ByDifferences<'_> {
    fn state_dim(&self) -> usize {
        self.0.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.0.control_dim()
    }
    fn channels(&self) -> usize {
        self.0.channels()
    }
    fn directions(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()> {
        self.0.directions(x, u, k, state, control)
    }
}

/// Nonlinear in x and u: h = (sin(x0) u0 u1, x1 u1²), g = (u0², x0 u1).
struct Curvy;
impl Noise for Curvy {
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        2
    }
    fn channels(&self) -> usize {
        1
    }
    fn directions(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()> {
        state.copy_from_slice(&[x[0].sin() * u[0] * u[1], x[1] * u[1] * u[1]]);
        control.copy_from_slice(&[u[0] * u[0], x[0] * u[1]]);
        Ok(())
    }
    fn directions_du(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        state_du: &mut [f64],
        control_du: &mut [f64],
    ) -> ModelResult<()> {
        state_du.copy_from_slice(&[x[0].sin() * u[1], x[0].sin() * u[0], 0.0, 2.0 * x[1] * u[1]]);
        control_du.copy_from_slice(&[2.0 * u[0], 0.0, 0.0, x[0]]);
        Ok(())
    }
}

fn derivatives(noise: &dyn Noise, x: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (n, m, p) = (noise.state_dim(), noise.control_dim(), noise.channels());
    let (mut h, mut g) = (vec![f64::NAN; p * n * m], vec![f64::NAN; p * m * m]);
    noise.directions_du(x, u, 3, &mut h, &mut g).unwrap();
    (h, g)
}

#[test]
fn exact_control_derivatives_match_the_finite_difference_default() {
    let mut rng = Rng::new(4);
    let models: Vec<Box<dyn Noise>> = vec![
        Box::new(Curvy),
        Box::new(SignalDependentNoise::new(&[0.3, 0.0, 1.5], 4).unwrap()),
        Box::new(AdditiveNoise::diagonal(&[1.0, 2.0], 3).unwrap()),
    ];
    for noise in &models {
        for _ in 0..20 {
            let x = rng.vec(noise.state_dim(), -2.0, 2.0);
            let u = rng.vec(noise.control_dim(), -2.0, 2.0);
            let exact = derivatives(noise.as_ref(), &x, &u);
            let fd = derivatives(&ByDifferences(noise.as_ref()), &x, &u);
            for (a, b) in exact.0.iter().chain(&exact.1).zip(fd.0.iter().chain(&fd.1)) {
                assert!((a - b).abs() < 1e-8 * (1.0 + a.abs()), "{a} vs {b}");
            }
        }
    }
}

#[test]
fn additive_noise_reproduces_its_covariance() {
    let mut rng = Rng::new(7);
    for n in [1, 2, 5] {
        // full rank and rank-deficient (positive semi-definite)
        for shift in [0.5, 0.0] {
            let mut cov = random_psd(&mut rng, n, 1.0, shift);
            if shift == 0.0 && n > 1 {
                // rank one: v vᵀ
                let v = rng.vec(n, -1.0, 1.0);
                for i in 0..n {
                    for j in 0..n {
                        cov[i * n + j] = v[i] * v[j];
                    }
                }
            }
            let noise = AdditiveNoise::new(&cov, 2).unwrap();
            let (mut h, mut g) = (vec![0.0; n * n], vec![1.0; 2 * n]);
            noise
                .directions(&[0.0; 5][..n], &[0.0; 2], 0, &mut h, &mut g)
                .unwrap();
            assert!(g.iter().all(|&v| v == 0.0));
            for i in 0..n {
                for j in 0..n {
                    let s: f64 = (0..n).map(|c| h[c * n + i] * h[c * n + j]).sum();
                    assert!(
                        (s - cov[i * n + j]).abs() < 1e-12,
                        "n {n}: {s} vs {}",
                        cov[i * n + j]
                    );
                }
            }
        }
    }
}

#[test]
fn bad_noise_models_are_named() {
    let invalid = |r: Result<AdditiveNoise, Error>| match r {
        Err(Error::Invalid { what, .. })
        | Err(Error::Definiteness { what, .. })
        | Err(Error::NonFinite { what, .. }) => what,
        other => panic!("{other:?}"),
    };
    assert_eq!(invalid(AdditiveNoise::new(&[1.0, 0.0, 0.0], 1)), "cov");
    assert_eq!(
        invalid(AdditiveNoise::new(&[1.0, 0.0, 0.0, -1.0], 1)),
        "cov"
    );
    assert_eq!(invalid(AdditiveNoise::new(&[1.0, 0.5, 0.0, 1.0], 1)), "cov");
    assert_eq!(invalid(AdditiveNoise::new(&[f64::NAN], 1)), "cov");
    assert_eq!(invalid(AdditiveNoise::new(&[1.0], 0)), "m");
    assert_eq!(
        invalid(AdditiveNoise::diagonal(&[1.0, -1.0], 1)),
        "variance"
    );
    for sigma in [&[-0.1][..], &[f64::INFINITY][..], &[][..]] {
        match SignalDependentNoise::new(sigma, 2) {
            Err(Error::Invalid { what, .. }) | Err(Error::NonFinite { what, .. }) => {
                assert_eq!(what, "sigma")
            }
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn a_problem_checks_its_noise() {
    let dynamics = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1).unwrap();
    let cost = QuadraticCost::diagonal(&[0.0; 2], &[0.1], &[1.0; 2], &[1.0, 0.0], 1.0).unwrap();
    let problem = Problem::new(dynamics, cost, vec![0.0; 2], 10).unwrap();
    let ok = problem
        .clone()
        .with_noise(SignalDependentNoise::new(&[0.2], 2).unwrap())
        .unwrap();
    assert_eq!(ok.noise.as_ref().map(|w| w.channels()), Some(1));
    assert!(format!("{ok:?}").contains("1 channels"));
    match problem.with_noise(SignalDependentNoise::new(&[0.2, 0.2], 2).unwrap()) {
        Err(Error::Invalid {
            what: "noise",
            reason,
        }) => {
            assert!(
                reason.contains("m = 2") && reason.contains("m = 1"),
                "{reason}"
            )
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
}
