//! A planar chain of 1–3 revolute segments in the horizontal plane — the
//! paper's 2-link arm (section 3.1) generalised to any segment data — with
//! its rigid-body dynamics and exact Jacobians.
//!
//! Segment `i` (0 = proximal) has mass `m_i`, length `l_i`, its centre of
//! mass at `s_i` from its proximal joint, and moment of inertia `I_i`
//! **about its proximal joint** (the paper's convention: `a3 = I2` in
//! eq. 26). With the joint angles `θ` (relative, joint `i` between segments
//! `i − 1` and `i`) and the absolute segment angles `φ_p = Σ_{j ≤ p} θ_j`
//! (`φ = T θ`, `T` lower-triangular ones), the kinetic energy is
//! `½ φ̇ᵀ H(φ) φ̇` with
//!
//! ```text
//! H_pq = δ_pq (I_p − m_p s_p²) + W_pq cos(φ_p − φ_q),
//! W_pq = Σ_{i ≥ max(p, q)} m_i ℓ_ip ℓ_iq,   ℓ_ip = l_p (p < i), s_i (p = i),
//! ```
//!
//! and Lagrange's equations give the joint accelerations
//!
//! ```text
//! M(θ) θ̈ = τ − B θ̇ − Tᵀ c(φ, φ̇),   M = Tᵀ H T,   c_p = Σ_q W_pq sin(φ_p − φ_q) φ̇_q²,
//! ```
//!
//! which for two segments is eq. (21)–(27): `M11 = a1 + 2 a2 cos θ2`,
//! `M12 = a3 + a2 cos θ2`, `M22 = a3` with `a1 = I1 + I2 + m2 l1²`,
//! `a2 = m2 l1 s2`, `a3 = I2`, and `Tᵀ c = C(θ, θ̇)` of eq. (22).

// Index loops mirror the sums over segments they implement.
#![allow(clippy::needless_range_loop)]

use ilqr_core::{ContinuousDynamics, Hessians, ModelResult};

use crate::arm::{ArmCore, ArmParams};
use crate::error::{approx, finite, non_negative, num, positive, BiomechError};

/// The most segments a chain has.
pub const MAX_SEGMENTS: usize = 3;

/// One rigid segment of a [`PlanarChain`].
///
/// ```
/// use biomech_models::chain::Segment;
/// // the paper's forearm: I about the elbow
/// let forearm = Segment { mass: 1.0, length: 0.33, com: 0.16, inertia: 0.045 };
/// assert!((forearm.inertia_about_com() - (0.045 - 1.0 * 0.16 * 0.16)).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Mass `m` (kg), positive.
    pub mass: f64,
    /// Length `l` (m), positive: from this segment's joint to the next one's
    /// (or to the hand).
    pub length: f64,
    /// Distance `s` (m) from the segment's proximal joint to its centre of
    /// mass, non-negative.
    pub com: f64,
    /// Moment of inertia `I` (kg m²) about the segment's proximal joint,
    /// greater than `m s²` (its inertia about the centre of mass is
    /// `I − m s²`, which must be positive).
    pub inertia: f64,
}

impl Segment {
    /// The moment of inertia about the centre of mass, `I − m s²`.
    pub fn inertia_about_com(&self) -> f64 {
        self.inertia - self.mass * self.com * self.com
    }
}

/// The segments, joint viscosity and joint ranges of a planar chain.
///
/// ```
/// use biomech_models::chain::ChainParams;
/// use biomech_models::ArmParams;
/// let arm = ChainParams::from_arm(&ArmParams::default());
/// assert_eq!(arm.segments.len(), 2);
/// assert!(arm.validate().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ChainParams {
    /// The segments, proximal first (1 to [`MAX_SEGMENTS`]).
    pub segments: Vec<Segment>,
    /// Joint viscosity `B` (N m s/rad), row-major k × k for k segments.
    pub viscosity: Vec<f64>,
    /// Joint ranges `(lower, upper)` (rad), one per joint, `lower < upper`:
    /// data for the models built on the chain (muscle length mappings,
    /// bounds); the dynamics do not read them.
    pub joint_range: Vec<(f64, f64)>,
}

impl ChainParams {
    /// The paper's 2-link arm as a chain (joint ranges (−π, π)).
    pub fn from_arm(arm: &ArmParams) -> Self {
        let segments = (0..2)
            .map(|i| Segment {
                mass: arm.mass[i],
                length: arm.length[i],
                com: arm.com[i],
                inertia: arm.inertia[i],
            })
            .collect();
        let pi = std::f64::consts::PI;
        Self {
            segments,
            viscosity: arm.friction.to_vec(),
            joint_range: vec![(-pi, pi); 2],
        }
    }

    /// The number of segments (and joints) k.
    pub fn segment_count(&self) -> usize {
        self.segments.len()
    }

    /// Checks the number of segments (1 to 3), each segment's values, the
    /// shape and finiteness of the viscosity, and the joint ranges; errors
    /// name the segment or joint and the field.
    pub fn validate(&self) -> Result<(), BiomechError> {
        let k = self.segments.len();
        if k == 0 || k > MAX_SEGMENTS {
            return Err(BiomechError::InvalidParameter {
                what: "segments",
                reason: format!("a chain has 1 to {MAX_SEGMENTS} segments, got {k}"),
            });
        }
        for (i, s) in self.segments.iter().enumerate() {
            let named = |e: BiomechError| match e {
                BiomechError::InvalidParameter { what, reason } => BiomechError::InvalidParameter {
                    what,
                    reason: format!("segment {i}: {reason}"),
                },
                other => other,
            };
            positive("segment.mass", s.mass).map_err(named)?;
            positive("segment.length", s.length).map_err(named)?;
            non_negative("segment.com", s.com).map_err(named)?;
            positive("segment.inertia", s.inertia).map_err(named)?;
            if s.inertia_about_com().partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return Err(BiomechError::InvalidParameter {
                    what: "segment.inertia",
                    reason: format!(
                        "segment {i}: the inertia about the proximal joint, {}, must exceed \
                         mass · com² = {} (the inertia about the centre of mass must be positive)",
                        num(s.inertia),
                        approx(s.mass * s.com * s.com)
                    ),
                });
            }
        }
        if self.viscosity.len() != k * k {
            return Err(BiomechError::Dimension {
                what: "viscosity",
                expected: k * k,
                got: self.viscosity.len(),
            });
        }
        finite("viscosity", &self.viscosity)?;
        if self.joint_range.len() != k {
            return Err(BiomechError::Dimension {
                what: "joint_range",
                expected: k,
                got: self.joint_range.len(),
            });
        }
        for (j, &(lo, hi)) in self.joint_range.iter().enumerate() {
            if lo.is_nan() || hi.is_nan() || lo >= hi {
                return Err(BiomechError::InvalidParameter {
                    what: "joint_range",
                    reason: format!(
                        "joint {j}: lower {} must be below upper {}",
                        num(lo),
                        num(hi)
                    ),
                });
            }
        }
        Ok(())
    }

    /// The joint positions and the hand (m), shoulder at the origin: k + 1
    /// points, the first the origin, the last the end of the last segment.
    ///
    /// ```
    /// use biomech_models::chain::ChainParams;
    /// use biomech_models::ArmParams;
    /// let chain = ChainParams::from_arm(&ArmParams::default());
    /// let points = chain.forward_kinematics(&[0.3, 0.4]);
    /// let hand = ArmParams::default().forward_kinematics([0.3, 0.4]).hand;
    /// assert!((points[2][0] - hand[0]).abs() < 1e-15 && (points[2][1] - hand[1]).abs() < 1e-15);
    /// ```
    pub fn forward_kinematics(&self, theta: &[f64]) -> Vec<[f64; 2]> {
        let mut points = vec![[0.0, 0.0]];
        let (mut phi, mut p) = (0.0, [0.0, 0.0]);
        for (s, t) in self.segments.iter().zip(theta) {
            phi += t;
            p = [p[0] + s.length * phi.cos(), p[1] + s.length * phi.sin()];
            points.push(p);
        }
        points
    }
}

/// The constant parts of the dynamics.
#[derive(Debug, Clone, Copy)]
struct Inertia {
    k: usize,
    /// `W_pq` (row-major k × k, symmetric).
    w: [f64; MAX_SEGMENTS * MAX_SEGMENTS],
    /// The diagonal of `H` without the cosine term: `I_p − m_p s_p²`.
    h0: [f64; MAX_SEGMENTS],
    b: [f64; MAX_SEGMENTS * MAX_SEGMENTS],
}

/// The quantities of one state.
struct Eval {
    /// `M⁻¹` (row-major k × k).
    minv: [f64; MAX_SEGMENTS * MAX_SEGMENTS],
    /// `θ̈`.
    acc: [f64; MAX_SEGMENTS],
    /// `sin(φ_p − φ_q)`, `cos(φ_p − φ_q)`, and `φ̇`.
    sin: [f64; MAX_SEGMENTS * MAX_SEGMENTS],
    cos: [f64; MAX_SEGMENTS * MAX_SEGMENTS],
    phid: [f64; MAX_SEGMENTS],
}

/// `[l ≤ p] − [l ≤ q]`: how `φ_p − φ_q` moves with `θ_l`.
fn dphi(l: usize, p: usize, q: usize) -> f64 {
    f64::from(u8::from(l <= p)) - f64::from(u8::from(l <= q))
}

impl Inertia {
    fn new(p: &ChainParams) -> Self {
        let k = p.segments.len();
        let mut w = [0.0; MAX_SEGMENTS * MAX_SEGMENTS];
        let mut h0 = [0.0; MAX_SEGMENTS];
        let ell = |i: usize, q: usize| {
            if q < i {
                p.segments[q].length
            } else {
                p.segments[i].com
            }
        };
        for a in 0..k {
            h0[a] = p.segments[a].inertia_about_com();
            for b in 0..k {
                w[a * k + b] = (a.max(b)..k)
                    .map(|i| p.segments[i].mass * ell(i, a) * ell(i, b))
                    .sum();
            }
        }
        let mut b = [0.0; MAX_SEGMENTS * MAX_SEGMENTS];
        b[..k * k].copy_from_slice(&p.viscosity);
        Self { k, w, h0, b }
    }

    /// `Tᵀ A T` of a k × k matrix `A` (both row-major): entry (j, l) is
    /// `Σ_{p ≥ j, q ≥ l} A_pq`.
    fn congruence(&self, a: &[f64]) -> [f64; MAX_SEGMENTS * MAX_SEGMENTS] {
        let k = self.k;
        let mut out = [0.0; MAX_SEGMENTS * MAX_SEGMENTS];
        for j in 0..k {
            for l in 0..k {
                out[j * k + l] = (j..k)
                    .flat_map(|p| (l..k).map(move |q| (p, q)))
                    .map(|(p, q)| a[p * k + q])
                    .sum();
            }
        }
        out
    }

    /// `Tᵀ v`: entry j is `Σ_{p ≥ j} v_p`.
    fn t_transpose(&self, v: &[f64]) -> [f64; MAX_SEGMENTS] {
        let mut out = [0.0; MAX_SEGMENTS];
        for j in 0..self.k {
            out[j] = v[j..self.k].iter().sum();
        }
        out
    }

    fn eval(&self, x: &[f64], tau: &[f64]) -> ModelResult<Eval> {
        let k = self.k;
        let (theta, w) = (&x[..k], &x[k..2 * k]);
        let (mut phi, mut phid) = ([0.0; MAX_SEGMENTS], [0.0; MAX_SEGMENTS]);
        let (mut acc_phi, mut acc_w) = (0.0, 0.0);
        for p in 0..k {
            acc_phi += theta[p];
            acc_w += w[p];
            phi[p] = acc_phi;
            phid[p] = acc_w;
        }
        let (mut sin, mut cos) = (
            [0.0; MAX_SEGMENTS * MAX_SEGMENTS],
            [0.0; MAX_SEGMENTS * MAX_SEGMENTS],
        );
        let mut h = [0.0; MAX_SEGMENTS * MAX_SEGMENTS];
        for p in 0..k {
            for q in 0..k {
                let (s, c) = (phi[p] - phi[q]).sin_cos();
                sin[p * k + q] = s;
                cos[p * k + q] = c;
                h[p * k + q] = self.w[p * k + q] * c + if p == q { self.h0[p] } else { 0.0 };
            }
        }
        let m = self.congruence(&h);
        let minv = invert(&m, k)?;
        // r = τ − B θ̇ − Tᵀ c
        let mut c = [0.0; MAX_SEGMENTS];
        for p in 0..k {
            c[p] = (0..k)
                .map(|q| self.w[p * k + q] * sin[p * k + q] * phid[q] * phid[q])
                .sum();
        }
        let tc = self.t_transpose(&c);
        let mut r = [0.0; MAX_SEGMENTS];
        for j in 0..k {
            let bw: f64 = (0..k).map(|l| self.b[j * k + l] * w[l]).sum();
            r[j] = tau[j] - bw - tc[j];
        }
        let mut acc = [0.0; MAX_SEGMENTS];
        for j in 0..k {
            acc[j] = (0..k).map(|l| minv[j * k + l] * r[l]).sum();
        }
        Ok(Eval {
            minv,
            acc,
            sin,
            cos,
            phid,
        })
    }
}

/// The inverse of a symmetric positive-definite k × k matrix (k ≤ 3), by
/// the adjugate; an error if it is singular.
fn invert(m: &[f64], k: usize) -> ModelResult<[f64; MAX_SEGMENTS * MAX_SEGMENTS]> {
    let mut inv = [0.0; MAX_SEGMENTS * MAX_SEGMENTS];
    let det = match k {
        1 => {
            inv[0] = 1.0;
            m[0]
        }
        2 => {
            inv[..4].copy_from_slice(&[m[3], -m[1], -m[2], m[0]]);
            m[0] * m[3] - m[1] * m[2]
        }
        _ => {
            let a = |i: usize, j: usize| m[i * 3 + j];
            for i in 0..3 {
                for j in 0..3 {
                    // cofactor (j, i): the adjugate is the transposed cofactors
                    let (r0, r1) = ((j + 1) % 3, (j + 2) % 3);
                    let (c0, c1) = ((i + 1) % 3, (i + 2) % 3);
                    inv[i * 3 + j] = a(r0, c0) * a(r1, c1) - a(r0, c1) * a(r1, c0);
                }
            }
            (0..3).map(|j| a(0, j) * inv[j * 3]).sum()
        }
    };
    if !(det.is_finite() && det > 0.0) {
        return Err(ilqr_core::ModelError::msg(format!(
            "planar chain: the mass matrix is not positive definite (det {det})"
        )));
    }
    for v in inv[..k * k].iter_mut() {
        *v /= det;
    }
    Ok(inv)
}

/// The torque-driven planar chain: state `(θ_1..θ_k, θ̇_1..θ̇_k)`, control
/// the joint torques `τ` (N m). Jacobians are exact (hand-derived, see the
/// [module docs](self)).
///
/// ```
/// use biomech_models::chain::{ChainParams, PlanarChain};
/// use biomech_models::{ArmParams, TorqueArm};
/// use ilqr_core::ContinuousDynamics;
/// let chain = PlanarChain::new(ChainParams::from_arm(&ArmParams::default()))?;
/// let arm = TorqueArm::new(ArmParams::default())?;
/// let (x, u) = ([0.2, 0.5, 0.3, -0.4], [0.1, -0.2]);
/// let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
/// chain.derivative(&x, &u, &mut a)?;
/// arm.derivative(&x, &u, &mut b)?;
/// assert!(a.iter().zip(&b).all(|(p, q)| (p - q).abs() < 1e-12)); // the paper's arm
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct PlanarChain {
    params: ChainParams,
    inertia: Inertia,
    /// Two segments: the 2-link closed forms of eq. (21)–(27) (the same
    /// equations, a third of the work of the general sums).
    two: Option<ArmCore>,
}

impl PlanarChain {
    /// A chain with validated parameters.
    pub fn new(params: ChainParams) -> Result<Self, BiomechError> {
        params.validate()?;
        let inertia = Inertia::new(&params);
        let two = (params.segments.len() == 2).then(|| {
            let (s1, s2) = (params.segments[0], params.segments[1]);
            let mut b = [0.0; 4];
            b.copy_from_slice(&params.viscosity);
            ArmCore {
                a1: s1.inertia + s2.inertia + s2.mass * s1.length * s1.length,
                a2: s2.mass * s1.length * s2.com,
                a3: s2.inertia,
                b,
            }
        });
        Ok(Self {
            params,
            inertia,
            two,
        })
    }

    /// The chain evaluated by the general sums of the [module docs](self)
    /// for any number of segments — [`PlanarChain::new`] uses the 2-link
    /// closed forms for two — the same model (a reference for tests).
    ///
    /// ```
    /// use biomech_models::chain::{ChainParams, PlanarChain};
    /// use biomech_models::ArmParams;
    /// use ilqr_core::ContinuousDynamics;
    /// let p = ChainParams::from_arm(&ArmParams::default());
    /// let (fast, general) = (PlanarChain::new(p.clone())?, PlanarChain::general(p)?);
    /// let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
    /// fast.derivative(&[0.1, 0.7, 0.5, -1.0], &[0.3, 0.1], &mut a)?;
    /// general.derivative(&[0.1, 0.7, 0.5, -1.0], &[0.3, 0.1], &mut b)?;
    /// assert!(a.iter().zip(&b).all(|(p, q)| (p - q).abs() < 1e-12));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn general(params: ChainParams) -> Result<Self, BiomechError> {
        let mut chain = Self::new(params)?;
        chain.two = None;
        Ok(chain)
    }

    /// The parameters.
    pub fn params(&self) -> &ChainParams {
        &self.params
    }

    /// The mass matrix `M(θ)` (row-major k × k).
    ///
    /// ```
    /// use biomech_models::chain::{ChainParams, PlanarChain};
    /// use biomech_models::ArmParams;
    /// let p = ArmParams::default();
    /// let chain = PlanarChain::new(ChainParams::from_arm(&p))?;
    /// let m = chain.mass_matrix(&[0.3, 1.0]);
    /// let expect = p.mass_matrix([0.3, 1.0]);
    /// assert!(m.iter().zip(&expect).all(|(a, b)| (a - b).abs() < 1e-15));
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub fn mass_matrix(&self, theta: &[f64]) -> Vec<f64> {
        let k = self.inertia.k;
        let mut h = [0.0; MAX_SEGMENTS * MAX_SEGMENTS];
        let mut phi = [0.0; MAX_SEGMENTS];
        let mut acc = 0.0;
        for p in 0..k {
            acc += theta[p];
            phi[p] = acc;
        }
        for p in 0..k {
            for q in 0..k {
                h[p * k + q] = self.inertia.w[p * k + q] * (phi[p] - phi[q]).cos()
                    + if p == q { self.inertia.h0[p] } else { 0.0 };
            }
        }
        self.inertia.congruence(&h)[..k * k].to_vec()
    }

    /// Kinetic energy `½ θ̇ᵀ M(θ) θ̇` (J) of a state.
    pub fn kinetic_energy(&self, x: &[f64]) -> f64 {
        let k = self.inertia.k;
        let m = self.mass_matrix(&x[..k]);
        let w = &x[k..2 * k];
        0.5 * (0..k)
            .flat_map(|i| (0..k).map(move |j| (i, j)))
            .map(|(i, j)| w[i] * m[i * k + j] * w[j])
            .sum::<f64>()
    }
}

impl ContinuousDynamics for PlanarChain {
    fn state_dim(&self) -> usize {
        2 * self.inertia.k
    }
    fn control_dim(&self) -> usize {
        self.inertia.k
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        if let Some(core) = &self.two {
            let e = core.eval(x, [u[0], u[1]]);
            xdot[..2].copy_from_slice(&x[2..4]);
            xdot[2..4].copy_from_slice(&e.acc);
            return Ok(());
        }
        let k = self.inertia.k;
        let e = self.inertia.eval(x, u)?;
        xdot[..k].copy_from_slice(&x[k..2 * k]);
        xdot[k..2 * k].copy_from_slice(&e.acc[..k]);
        Ok(())
    }
    /// Differences of the exact Jacobians along the states only: the
    /// torques enter linearly (`θ̈ = M⁻¹ (τ − …)`), so the second derivatives
    /// in them vanish, and the mixed ones come from the state directions.
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        ilqr_core::state_second_derivatives(self, x, u, w, out)
    }
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        let k = self.inertia.k;
        let n = 2 * k;
        let minv = self.state_jacobian(x, u, fx, n)?;
        fu[..n * k].fill(0.0);
        fu[k * k..n * k].copy_from_slice(&minv[..k * k]);
        Ok(())
    }
}

impl PlanarChain {
    /// `∂(θ̇, θ̈)/∂(θ, θ̇)` at torques `tau` held fixed, into rows `0..2k`,
    /// columns `0..2k` of `fx` (row stride `n`; other columns untouched),
    /// and `M⁻¹` (row-major k × k), which is `∂θ̈/∂τ`.
    pub(crate) fn state_jacobian(
        &self,
        x: &[f64],
        tau: &[f64],
        fx: &mut [f64],
        n: usize,
    ) -> ModelResult<[f64; MAX_SEGMENTS * MAX_SEGMENTS]> {
        if let Some(core) = &self.two {
            let e = core.eval(x, [tau[0], tau[1]]);
            core.jacobian_rows(x, &e, fx, n);
            let mut minv = [0.0; MAX_SEGMENTS * MAX_SEGMENTS];
            minv[..4].copy_from_slice(&e.minv);
            return Ok(minv);
        }
        let k = self.inertia.k;
        let e = self.inertia.eval(x, tau)?;
        let w = &self.inertia.w;
        for r in 0..2 * k {
            fx[r * n..r * n + 2 * k].fill(0.0);
        }
        for j in 0..k {
            fx[j * n + k + j] = 1.0;
        }
        // ∂r/∂θ_l − (∂M/∂θ_l) θ̈ and ∂r/∂θ̇_l, columns l
        let mut dr_theta = [0.0; MAX_SEGMENTS * MAX_SEGMENTS];
        let mut dr_w = [0.0; MAX_SEGMENTS * MAX_SEGMENTS];
        let t_acc = {
            // φ̈ = T θ̈
            let mut a = [0.0; MAX_SEGMENTS];
            let mut s = 0.0;
            for p in 0..k {
                s += e.acc[p];
                a[p] = s;
            }
            a
        };
        for l in 0..k {
            // ∂c_p/∂θ_l and ∂c_p/∂θ̇_l; (∂H/∂θ_l) φ̈
            let (mut dc, mut dcw, mut dh_acc) = (
                [0.0; MAX_SEGMENTS],
                [0.0; MAX_SEGMENTS],
                [0.0; MAX_SEGMENTS],
            );
            for p in 0..k {
                for q in 0..k {
                    let pq = p * k + q;
                    let d = dphi(l, p, q);
                    let wq2 = e.phid[q] * e.phid[q];
                    dc[p] += w[pq] * e.cos[pq] * d * wq2;
                    if l <= q {
                        dcw[p] += w[pq] * e.sin[pq] * 2.0 * e.phid[q];
                    }
                    dh_acc[p] -= w[pq] * e.sin[pq] * d * t_acc[q];
                }
            }
            let (tdc, tdcw, tdh) = (
                self.inertia.t_transpose(&dc),
                self.inertia.t_transpose(&dcw),
                self.inertia.t_transpose(&dh_acc),
            );
            for j in 0..k {
                dr_theta[j * k + l] = -tdc[j] - tdh[j];
                dr_w[j * k + l] = -self.inertia.b[j * k + l] - tdcw[j];
            }
        }
        for j in 0..k {
            for l in 0..k {
                let row = &e.minv[j * k..(j + 1) * k];
                fx[(k + j) * n + l] = (0..k).map(|i| row[i] * dr_theta[i * k + l]).sum();
                fx[(k + j) * n + k + l] = (0..k).map(|i| row[i] * dr_w[i * k + l]).sum();
            }
        }
        Ok(e.minv)
    }
}
