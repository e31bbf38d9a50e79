//! Problem definition, part 4: noise, for the stochastic method
//! ([`Method::Ilqg`](crate::Method::Ilqg)) and closed-loop simulation.
//!
//! A noise model has `p` channels, each driven by its own standard normal
//! ξᵢ drawn afresh at every step, acting on the control and on the next
//! state:
//!
//! ```text
//! u'    = u + Σᵢ gᵢ(x, u, k) ξᵢ                 control noise (motor noise)
//! x⁺    = f(x, u', k) + Σᵢ hᵢ(x, u, k) ξᵢ        state noise
//! ```
//!
//! Linearised around a nominal (x̄, ū) with the step's Jacobians A, B, this
//! is the model of Todorov & Li (2005):
//! `δx⁺ = A δx + B δu + Σᵢ (cᵢ + Cᵢ δu) ξᵢ` with `cᵢ = hᵢ + B gᵢ` and
//! `Cᵢ = ∂hᵢ/∂u + B ∂gᵢ/∂u`.
//!
//! [`AdditiveNoise`] is state noise of a given covariance per step;
//! [`SignalDependentNoise`] is control noise whose standard deviation is
//! proportional to each control (Harris & Wolpert 1998; Todorov 2005).
//! Any other model implements [`Noise`]: its directions, and their control
//! derivatives if they are known (central finite differences otherwise).

use crate::error::{check_finite, Error, ModelResult};
use crate::problem::finite_diff;
use crate::scratch::with_scratch;

/// A noise model: `channels()` directions per step on the control (`gᵢ`)
/// and on the next state (`hᵢ`); see the [module docs](self).
///
/// ```
/// use ilqr_core::{ModelResult, Noise};
/// /// Velocity noise whose size grows with the speed: h = 0.1 |v| e_v.
/// struct SpeedNoise;
/// impl Noise for SpeedNoise {
///     fn state_dim(&self) -> usize { 2 }
///     fn control_dim(&self) -> usize { 1 }
///     fn channels(&self) -> usize { 1 }
///     fn directions(&self, x: &[f64], _u: &[f64], _k: usize,
///                   state: &mut [f64], control: &mut [f64]) -> ModelResult<()> {
///         state.copy_from_slice(&[0.0, 0.1 * x[1].abs()]);
///         control.fill(0.0);
///         Ok(())
///     }
/// }
/// let (mut h_u, mut g_u) = (vec![1.0; 2], vec![1.0; 1]);
/// SpeedNoise.directions_du(&[0.0, 2.0], &[0.5], 0, &mut h_u, &mut g_u).unwrap();
/// assert!(h_u.iter().chain(&g_u).all(|v| v.abs() < 1e-9)); // no control dependence
/// ```
pub trait Noise: Send + Sync {
    /// State dimension n.
    fn state_dim(&self) -> usize;
    /// Control dimension m.
    fn control_dim(&self) -> usize;
    /// Number of channels p.
    fn channels(&self) -> usize;

    /// The directions at step `k` from `(x, u)`: `state` (p × n, row i is
    /// `hᵢ`) and `control` (p × m, row i is `gᵢ`), row-major; a channel that
    /// does not act on one of them has zeros there.
    fn directions(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()>;

    /// Their control derivatives: `state_du` (p blocks of n × m, block i is
    /// `∂hᵢ/∂u`) and `control_du` (p blocks of m × m, `∂gᵢ/∂u`), row-major.
    /// Default: central finite differences of [`Noise::directions`].
    fn directions_du(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state_du: &mut [f64],
        control_du: &mut [f64],
    ) -> ModelResult<()> {
        let (n, m, p) = (self.state_dim(), self.control_dim(), self.channels());
        let out = p * (n + m);
        // the directions as one vector [h; g] of u: its u-Jacobian is
        // [∂h/∂u; ∂g/∂u] in exactly the two layouts asked for
        with_scratch(out * (n + m + 1), |s| {
            let (ju, jx) = s.split_at_mut(out * m);
            let jx = &mut jx[..out * n];
            finite_diff::jacobians(
                out,
                x,
                u,
                |x, u, y| {
                    let (h, g) = y.split_at_mut(p * n);
                    self.directions(x, u, k, h, g)
                },
                jx,
                ju,
            )?;
            state_du.copy_from_slice(&ju[..p * n * m]);
            control_du.copy_from_slice(&ju[p * n * m..]);
            Ok(())
        })
    }
}

impl<T: Noise + ?Sized> Noise for &T {
    fn state_dim(&self) -> usize {
        (**self).state_dim()
    }
    fn control_dim(&self) -> usize {
        (**self).control_dim()
    }
    fn channels(&self) -> usize {
        (**self).channels()
    }
    fn directions(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()> {
        (**self).directions(x, u, k, state, control)
    }
    fn directions_du(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state_du: &mut [f64],
        control_du: &mut [f64],
    ) -> ModelResult<()> {
        (**self).directions_du(x, u, k, state_du, control_du)
    }
}

/// State noise of covariance `Σ` per step: `x⁺ = f(x, u) + w`, `w ~ N(0,
/// Σ)`, as p = n channels `hᵢ = √λᵢ vᵢ` (Σ's eigenpairs), independent of
/// `x` and `u`.
///
/// ```
/// use ilqr_core::{AdditiveNoise, Noise};
/// // per-step standard deviations 0.01 (position) and 0.1 (velocity), one control
/// let noise = AdditiveNoise::diagonal(&[1e-4, 1e-2], 1).unwrap();
/// assert_eq!(noise.channels(), 2);
/// let (mut h, mut g) = (vec![0.0; 4], vec![1.0; 2]);
/// noise.directions(&[0.0; 2], &[0.0], 0, &mut h, &mut g).unwrap();
/// let norms: Vec<f64> = h.chunks(2).map(|r| r.iter().map(|v| v * v).sum::<f64>().sqrt()).collect();
/// assert!((norms[0] - 0.01).abs() < 1e-12 && (norms[1] - 0.1).abs() < 1e-12);
/// assert_eq!(g, [0.0; 2]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct AdditiveNoise {
    n: usize,
    m: usize,
    /// p × n: row i is `hᵢ`.
    rows: Vec<f64>,
}

impl AdditiveNoise {
    /// From the per-step covariance `cov` (n × n, row-major, symmetric
    /// positive semi-definite) for a system of `m` controls.
    pub fn new(cov: &[f64], m: usize) -> Result<Self, Error> {
        let n = (cov.len() as f64).sqrt().round() as usize;
        if n * n != cov.len() || n == 0 {
            return Err(Error::Invalid {
                what: "cov",
                reason: format!(
                    "must be a non-empty square matrix in row-major order, but has {} entries",
                    cov.len()
                ),
            });
        }
        check_finite("cov", cov)?;
        let diagonal = crate::problem::cost::is_diagonal(cov, n);
        // a diagonal is its own eigendecomposition, checked in O(n); any
        // other is checked by the one decomposition that gives the channels
        let eig = if diagonal {
            crate::problem::cost::check_psd("cov", cov, n, true)?;
            None
        } else {
            Some(crate::problem::cost::psd_eigen("cov", cov, n)?)
        };
        if m == 0 {
            return Err(Error::Invalid {
                what: "m",
                reason: "the control dimension must be at least 1".into(),
            });
        }
        let mut rows = vec![0.0; n * n];
        match eig {
            None => {
                for i in 0..n {
                    rows[i * n + i] = cov[i * n + i].max(0.0).sqrt();
                }
            }
            Some(eig) => {
                for i in 0..n {
                    let scale = eig.eigenvalues[i].max(0.0).sqrt();
                    for r in 0..n {
                        rows[i * n + r] = scale * eig.eigenvectors[(r, i)];
                    }
                }
            }
        }
        Ok(Self { n, m, rows })
    }

    /// Independent state noise of per-step variance `variance[i]` (≥ 0) on
    /// state i, for a system of `m` controls.
    pub fn diagonal(variance: &[f64], m: usize) -> Result<Self, Error> {
        check_finite("variance", variance)?;
        if let Some(i) = variance.iter().position(|&v| v < 0.0) {
            return Err(Error::Invalid {
                what: "variance",
                reason: format!("entry {i} is negative ({})", variance[i]),
            });
        }
        let n = variance.len();
        let mut cov = vec![0.0; n * n];
        for (i, v) in variance.iter().enumerate() {
            cov[i * n + i] = *v;
        }
        Self::new(&cov, m)
    }
}

impl Noise for AdditiveNoise {
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.m
    }
    fn channels(&self) -> usize {
        self.n
    }
    fn directions(
        &self,
        _x: &[f64],
        _u: &[f64],
        _k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()> {
        state.copy_from_slice(&self.rows);
        control.fill(0.0);
        Ok(())
    }
    fn directions_du(
        &self,
        _x: &[f64],
        _u: &[f64],
        _k: usize,
        state_du: &mut [f64],
        control_du: &mut [f64],
    ) -> ModelResult<()> {
        state_du.fill(0.0);
        control_du.fill(0.0);
        Ok(())
    }
}

/// Control noise whose standard deviation is proportional to the control:
/// `u'ⱼ = uⱼ (1 + σⱼ ξⱼ)` at every step, one channel per control — the
/// motor noise of Harris & Wolpert (1998) in the discrete-time form of
/// Todorov (2005). `σⱼ` is the per-step relative standard deviation of
/// control j.
///
/// ```
/// use ilqr_core::{Noise, SignalDependentNoise};
/// let noise = SignalDependentNoise::new(&[0.5, 0.5], 4).unwrap();
/// let (mut h, mut g) = (vec![0.0; 8], vec![0.0; 4]);
/// noise.directions(&[0.0; 4], &[0.2, -1.0], 0, &mut h, &mut g).unwrap();
/// assert_eq!(g, [0.1, 0.0, 0.0, -0.5]); // row j: σⱼ uⱼ eⱼ
/// assert_eq!(h, [0.0; 8]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SignalDependentNoise {
    n: usize,
    sigma: Vec<f64>,
}

impl SignalDependentNoise {
    /// From the relative standard deviations `sigma` (m, each ≥ 0) for a
    /// system of `n` states.
    pub fn new(sigma: &[f64], n: usize) -> Result<Self, Error> {
        check_finite("sigma", sigma)?;
        if let Some(i) = sigma.iter().position(|&v| v < 0.0) {
            return Err(Error::Invalid {
                what: "sigma",
                reason: format!("entry {i} is negative ({})", sigma[i]),
            });
        }
        if sigma.is_empty() || n == 0 {
            return Err(Error::Invalid {
                what: "sigma",
                reason: format!(
                    "needs at least one control and one state, got m = {}, n = {n}",
                    sigma.len()
                ),
            });
        }
        Ok(Self {
            n,
            sigma: sigma.to_vec(),
        })
    }

    /// The relative standard deviations σ.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }
}

impl Noise for SignalDependentNoise {
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.sigma.len()
    }
    fn channels(&self) -> usize {
        self.sigma.len()
    }
    fn directions(
        &self,
        _x: &[f64],
        u: &[f64],
        _k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()> {
        let m = self.sigma.len();
        state.fill(0.0);
        control.fill(0.0);
        for j in 0..m {
            control[j * m + j] = self.sigma[j] * u[j];
        }
        Ok(())
    }
    fn directions_du(
        &self,
        _x: &[f64],
        _u: &[f64],
        _k: usize,
        state_du: &mut [f64],
        control_du: &mut [f64],
    ) -> ModelResult<()> {
        let m = self.sigma.len();
        state_du.fill(0.0);
        control_du.fill(0.0);
        for j in 0..m {
            control_du[j * m * m + j * m + j] = self.sigma[j];
        }
        Ok(())
    }
}

/// Checks that `noise` fits a system of `n` states and `m` controls.
pub(crate) fn check_noise(noise: &dyn Noise, n: usize, m: usize) -> Result<(), Error> {
    let (nn, nm) = (noise.state_dim(), noise.control_dim());
    if (nn, nm) != (n, m) {
        return Err(Error::Invalid {
            what: "noise",
            reason: format!(
                "the noise is for n = {nn} states and m = {nm} controls, but the dynamics have \
                 n = {n}, m = {m}"
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::cost::dense_checks;

    #[test]
    fn a_diagonal_covariance_is_checked_and_split_without_a_decomposition() {
        let before = dense_checks();
        let noise = AdditiveNoise::diagonal(&vec![2.0; 4000], 1).unwrap();
        assert_eq!(
            dense_checks(),
            before,
            "a diagonal covariance was decomposed"
        );
        assert_eq!(noise.channels(), 4000);
        assert_eq!(noise.rows[4001], 2f64.sqrt());
        assert!(matches!(
            AdditiveNoise::diagonal(&[1.0, 0.0], 1).map(|w| w.rows),
            Ok(r) if r == [1.0, 0.0, 0.0, 0.0]
        ));
        // the channels those of the eigendecomposition the dense path takes
        let variance = [1e-4, 0.0, 2.5, 1e-2];
        let cov: Vec<f64> = (0..16)
            .map(|k| if k % 5 == 0 { variance[k / 5] } else { 0.0 })
            .collect();
        let eig = nalgebra::DMatrix::from_row_slice(4, 4, &cov).symmetric_eigen();
        let dense: Vec<f64> = (0..16)
            .map(|k| eig.eigenvalues[k / 4].max(0.0).sqrt() * eig.eigenvectors[(k % 4, k / 4)])
            .collect();
        assert_eq!(AdditiveNoise::new(&cov, 1).unwrap().rows, dense);
        // a negative variance on the diagonal is the same error as before
        match AdditiveNoise::new(&[1.0, 0.0, 0.0, -1.0], 1) {
            Err(Error::Definiteness {
                what: "cov",
                reason,
            }) => {
                assert!(reason.contains("eigenvalue -1e0"), "{reason}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_dense_covariance_is_decomposed_once() {
        let before = dense_checks();
        let noise = AdditiveNoise::new(&[2.0, 1.0, 1.0, 2.0], 1).unwrap();
        assert_eq!(dense_checks(), before + 1);
        let mut sigma = [0.0; 4];
        for h in noise.rows.chunks(2) {
            for i in 0..2 {
                for j in 0..2 {
                    sigma[i * 2 + j] += h[i] * h[j];
                }
            }
        }
        for (s, c) in sigma.iter().zip([2.0, 1.0, 1.0, 2.0]) {
            assert!((s - c).abs() < 1e-12, "{sigma:?}");
        }
        assert!(matches!(
            AdditiveNoise::new(&[1.0, 2.0, 2.0, 1.0], 1),
            Err(Error::Definiteness { what: "cov", .. })
        ));
    }
}
