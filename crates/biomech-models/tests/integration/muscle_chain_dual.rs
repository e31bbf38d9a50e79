//! An independent forward-mode dual-number implementation of the
//! muscle-driven planar chain (`MuscleChain`), written from the equations of
//! the module docs of `chain.rs` and `muscle_chain.rs` and generic over
//! `num_dual::DualNum`: its values must equal `MuscleChain::derivative` to
//! rounding (so that it is the same model) and its dual-number Jacobians
//! the library's hand-derived ones, for seeded random chains of 1–3
//! segments with random muscle layouts (cosine and polynomial moment arms)
//! and both curve families, for the paper's arm as data and for the three
//! shipped model files.
//!
//! The implementation shares no code with the library: the rigid-body part
//! is derived from the segments' centre-of-mass kinematics (Kane's
//! equations: `Σ_i m_i J_iᵀ a_i + I_c,i ω-Jacobianᵀ φ̈_i = τ − B θ̇`), not
//! from the library's `H`/`W` sums; the moment arms, excursions, length
//! mapping, both tension-curve families and the activation dynamics are
//! evaluated from their documented closed forms, the length mapping's
//! constants recomputed from the parameters.
//!
//! Adding a moment-arm form: a variant of [`ArmForm`], its conversion in
//! [`ArmForm::of`] and its `(r, ∫₀^θ r)` in [`moment_arm`] — the only place
//! arms are evaluated. Adding a length mapping: a variant of [`LengthMap`],
//! built in [`length_map`] and evaluated in [`muscle_length`].
//!
//! `cargo test --release -p biomech-models --test integration --
//! muscle_chain_dual:: --nocapture` prints the measured largest errors and the time.

// Index loops mirror the sums over segments, joints and muscles.
#![allow(clippy::needless_range_loop)]

use crate::common;

use biomech_models::chain::{ChainParams, Segment};
use biomech_models::model_file::{Model, ModelFile};
use biomech_models::muscle_chain::{
    Arm, Curves, MuscleChain, MuscleChainParams, MuscleSpec, MAX_POLYNOMIAL,
};
use biomech_models::{ArmParams, DeGrooteCurves, MuscleParams, TensionParams};
use common::{paper_tension, random_chain_point, random_muscle_chain, Rng};
use ilqr_core::ContinuousDynamics;
use num_dual::{DualNum, DualSVec64};

/// The scalars the model is generic over: `f64` and the dual numbers.
trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// Tolerance of the values against `MuscleChain::derivative` (relative).
const VALUE_TOL: f64 = 1e-12;
/// Tolerance of the Jacobian entries (relative, see [`jacobian_error`]).
const JACOBIAN_TOL: f64 = 1e-10;

// ---------------------------------------------------------------------------
// Moment arms and length mapping: the one place they are evaluated.

/// A moment-arm form as the generic code evaluates it.
#[derive(Debug, Clone, Copy)]
enum ArmForm {
    /// `r(θ) = a + b cos(c θ)` (`c = 0`: the constant `a + b`).
    Cosine { a: f64, b: f64, c: f64 },
    /// `r(θ) = Σ_q p_q θ^q` over the first `len` coefficients.
    Polynomial {
        p: [f64; MAX_POLYNOMIAL],
        len: usize,
    },
}

impl ArmForm {
    /// The form of one of the library's moment arms.
    fn of(r: &Arm) -> Self {
        match r {
            Arm::Cosine(r) => ArmForm::Cosine {
                a: r.a,
                b: r.b,
                c: r.c,
            },
            Arm::Polynomial(coefficients) => {
                let mut p = [0.0; MAX_POLYNOMIAL];
                p[..coefficients.len()].copy_from_slice(coefficients);
                ArmForm::Polynomial {
                    p,
                    len: coefficients.len(),
                }
            }
        }
    }
}

/// The moment arm `r(θ)` and the excursion `∫₀^θ r` of one arm.
fn moment_arm<D: Scalar>(form: &ArmForm, theta: D) -> (D, D) {
    match *form {
        ArmForm::Cosine { a, b, c } => {
            if c == 0.0 {
                (D::from(a + b), theta * (a + b))
            } else {
                let ct = theta * c;
                (ct.cos() * b + a, theta * a + ct.sin() * (b / c))
            }
        }
        ArmForm::Polynomial { p, len } => {
            // term by term, powers by repeated multiplication (not Horner,
            // as the library evaluates them)
            let (mut r, mut e, mut power) = (D::from(0.0), D::from(0.0), D::from(1.0));
            for (q, coefficient) in p[..len].iter().enumerate() {
                r += power * *coefficient;
                power *= theta;
                e += power * (*coefficient / (q + 1) as f64);
            }
            (r, e)
        }
    }
}

/// How a muscle's excursion `L(θ)` becomes its normalised length.
#[derive(Debug, Clone, Copy)]
enum LengthMap {
    /// `l = offset + scale L(θ)`, `v = scale dL/dt`.
    Linear { offset: f64, scale: f64 },
}

/// The total excursion `L(θ) = Σ_j ∫₀^θj r_j` of a muscle's arms.
fn excursion(arms: &[(usize, ArmForm)], theta: &[f64]) -> f64 {
    arms.iter().map(|(j, f)| moment_arm(f, theta[*j]).1).sum()
}

/// The muscle's length mapping, recomputed from its parameters: `L`
/// mapped linearly onto `[length_at_min, length_at_max]` between the lower
/// and the upper ends of every joint's range.
fn length_map(spec: &MuscleSpec, arms: &[(usize, ArmForm)], chain: &ChainParams) -> LengthMap {
    let lo: Vec<f64> = chain.joint_range.iter().map(|r| r.0).collect();
    let hi: Vec<f64> = chain.joint_range.iter().map(|r| r.1).collect();
    let (e_lo, e_hi) = (excursion(arms, &lo), excursion(arms, &hi));
    let scale = (spec.length_at_max - spec.length_at_min) / (e_hi - e_lo);
    LengthMap::Linear {
        offset: spec.length_at_min - scale * e_lo,
        scale,
    }
}

/// `(l, v)` from the excursion `L` and its rate `dL/dt = Σ_j r_j θ̇_j`.
fn muscle_length<D: Scalar>(map: &LengthMap, exc: D, rate: D) -> (D, D) {
    match *map {
        LengthMap::Linear { offset, scale } => (exc * scale + offset, rate * scale),
    }
}

// ---------------------------------------------------------------------------
// Tension curves.

/// De Groote et al.'s `T = a f_L(l) f_V(v / v_max) + f_PE(l)` (rigid
/// tendon), from the closed forms of `degroote.rs`'s module docs.
fn degroote_tension<D: Scalar>(c: &DeGrooteCurves, vmax: f64, a: D, l: D, v: D) -> D {
    let term = |b1: f64, b2: f64, b3: f64, b4: f64| {
        let u = (l - b2) / (l * b4 + b3);
        (u * u * -0.5).exp() * b1
    };
    let fl = term(c.b11, c.b21, c.b31, c.b41)
        + term(c.b12, c.b22, c.b32, c.b42)
        + term(c.b13, c.b23, c.b33, c.b43);
    let fpe = ((l - 1.0) * (c.k_pe / c.e0)).exp_m1() / c.k_pe.exp_m1();
    let fv = (v / vmax * c.d2 + c.d3).asinh() * c.d1 + c.d4;
    a * fl * fv + fpe
}

#[derive(Debug, Clone, Copy)]
enum Tension {
    Paper(TensionParams),
    DeGroote(DeGrooteCurves, f64),
}

impl Tension {
    fn eval<D: Scalar>(&self, a: D, l: D, v: D) -> D {
        match self {
            Tension::Paper(t) => paper_tension(t, a, l, v),
            Tension::DeGroote(c, vmax) => degroote_tension(c, *vmax, a, l, v),
        }
    }
}

// ---------------------------------------------------------------------------
// The model.

struct Muscle {
    arms: Vec<(usize, ArmForm)>,
    map: LengthMap,
    max_force: f64,
}

/// The muscle chain, generic over the scalar.
struct Generic {
    segments: Vec<Segment>,
    /// Row-major k × k.
    viscosity: Vec<f64>,
    muscles: Vec<Muscle>,
    tension: Tension,
    t_act: f64,
    t_deact: f64,
}

impl Generic {
    fn new(p: &MuscleChainParams) -> Self {
        let muscles = p
            .muscles
            .iter()
            .map(|m| {
                let arms: Vec<_> = m
                    .moment_arms
                    .iter()
                    .map(|(j, r)| (*j, ArmForm::of(r)))
                    .collect();
                Muscle {
                    map: length_map(m, &arms, &p.chain),
                    arms,
                    max_force: m.max_force,
                }
            })
            .collect();
        let tension = match p.curves {
            Curves::Paper(t) => Tension::Paper(t),
            Curves::DeGroote {
                curves,
                max_velocity,
            } => Tension::DeGroote(curves, max_velocity),
        };
        Self {
            segments: p.chain.segments.clone(),
            viscosity: p.chain.viscosity.clone(),
            muscles,
            tension,
            t_act: p.t_act,
            t_deact: p.t_deact,
        }
    }

    fn k(&self) -> usize {
        self.segments.len()
    }

    /// `(l, v)` of every muscle and the joint torques `τ_j = Σ_i r_ij F_i`.
    fn muscles<D: Scalar>(&self, theta: &[D], omega: &[D], act: &[D]) -> (Vec<(D, D)>, Vec<D>) {
        let mut tau = vec![D::from(0.0); self.k()];
        let mut lv = Vec::with_capacity(self.muscles.len());
        for (i, m) in self.muscles.iter().enumerate() {
            let (mut exc, mut rate) = (D::from(0.0), D::from(0.0));
            let mut r = Vec::with_capacity(m.arms.len());
            for (j, form) in &m.arms {
                let (rj, ej) = moment_arm(form, theta[*j]);
                exc += ej;
                rate += rj * omega[*j];
                r.push(rj);
            }
            let (l, v) = muscle_length(&m.map, exc, rate);
            let force = self.tension.eval(act[i], l, v) * m.max_force;
            for ((j, _), rj) in m.arms.iter().zip(&r) {
                tau[*j] += *rj * force;
            }
            lv.push((l, v));
        }
        (lv, tau)
    }

    /// The joint accelerations `θ̈` of the rigid chain, from first
    /// principles. With the absolute angles `φ_q = Σ_{j ≤ q} θ_j`, the unit
    /// vectors `e_q = (cos φ_q, sin φ_q)`, `n_q = (−sin φ_q, cos φ_q)` and
    /// the levers `ℓ_iq = l_q (q < i)`, `s_i (q = i)`, segment `i`'s centre
    /// of mass moves at `v_i = Σ_{q ≤ i} ℓ_iq φ̇_q n_q = Σ_j J_ij θ̇_j` with
    /// `J_ij = Σ_{j ≤ q ≤ i} ℓ_iq n_q`, and accelerates at `J_i θ̈ + c_i`,
    /// `c_i = −Σ_{q ≤ i} ℓ_iq φ̇_q² e_q`; its angular velocity `φ̇_i` has
    /// partials 1 for `j ≤ i`. Kane's equations give
    /// `M θ̈ = τ − B θ̇ − h`, `M_jl = Σ_i m_i J_ij · J_il + [j, l ≤ i] I_c,i`,
    /// `h_j = Σ_i m_i J_ij · c_i`, with `I_c,i = I_i − m_i s_i²` (`inertia`
    /// is about the proximal joint).
    fn accelerations<D: Scalar>(&self, theta: &[D], omega: &[D], tau: &[D]) -> Vec<D> {
        let k = self.k();
        let zero = D::from(0.0);
        let (mut phi, mut phid) = (vec![zero; k], vec![zero; k]);
        let (mut sp, mut sw) = (zero, zero);
        for q in 0..k {
            sp += theta[q];
            sw += omega[q];
            phi[q] = sp;
            phid[q] = sw;
        }
        let e: Vec<[D; 2]> = phi.iter().map(|p| [p.cos(), p.sin()]).collect();
        let n: Vec<[D; 2]> = e.iter().map(|v| [-v[1], v[0]]).collect();
        let lever = |i: usize, q: usize| {
            if q < i {
                self.segments[q].length
            } else {
                self.segments[i].com
            }
        };
        // jac[i][j], c[i]
        let mut jac = vec![vec![[zero; 2]; k]; k];
        let mut c = vec![[zero; 2]; k];
        for i in 0..k {
            for j in 0..=i {
                for q in j..=i {
                    for d in 0..2 {
                        jac[i][j][d] += n[q][d] * lever(i, q);
                    }
                }
            }
            for q in 0..=i {
                for d in 0..2 {
                    c[i][d] -= e[q][d] * phid[q] * phid[q] * lever(i, q);
                }
            }
        }
        let dot = |a: &[D; 2], b: &[D; 2]| a[0] * b[0] + a[1] * b[1];
        let mut m = vec![zero; k * k];
        let mut rhs = vec![zero; k];
        for j in 0..k {
            for l in 0..k {
                for i in j.max(l)..k {
                    let s = &self.segments[i];
                    m[j * k + l] +=
                        dot(&jac[i][j], &jac[i][l]) * s.mass + (s.inertia - s.mass * s.com * s.com);
                }
            }
            let mut h = zero;
            for i in j..k {
                h += dot(&jac[i][j], &c[i]) * self.segments[i].mass;
            }
            let mut bw = zero;
            for l in 0..k {
                bw += omega[l] * self.viscosity[j * k + l];
            }
            rhs[j] = tau[j] - bw - h;
        }
        solve(m, rhs)
    }

    /// `ẋ = (θ̇, θ̈, ȧ)`.
    fn f<D: Scalar>(&self, x: &[D], u: &[D]) -> Vec<D> {
        let k = self.k();
        let (theta, omega, act) = (&x[..k], &x[k..2 * k], &x[2 * k..]);
        let (_, tau) = self.muscles(theta, omega, act);
        let mut out = omega.to_vec();
        out.extend(self.accelerations(theta, omega, &tau));
        for (a, u) in act.iter().zip(u) {
            // eq. (30): the time constant of the branch of the real parts
            let t = if u.re() > a.re() {
                *u * (self.t_act - self.t_deact) + self.t_deact
            } else {
                D::from(self.t_deact)
            };
            out.push((*u - *a) / t);
        }
        out
    }

    /// Normalised muscle lengths at joint angles `theta`.
    fn lengths(&self, theta: &[f64]) -> Vec<f64> {
        let zero = vec![0.0; theta.len()];
        let act = vec![0.0; self.muscles.len()];
        self.muscles(theta, &zero, &act)
            .0
            .iter()
            .map(|lv| lv.0)
            .collect()
    }
}

/// `m⁻¹ b` by Gaussian elimination (m symmetric positive definite, k ≤ 3).
fn solve<D: Scalar>(mut m: Vec<D>, mut b: Vec<D>) -> Vec<D> {
    let k = b.len();
    for c in 0..k {
        for r in c + 1..k {
            let f = m[r * k + c] / m[c * k + c];
            for cc in c..k {
                let v = m[c * k + cc];
                m[r * k + cc] -= f * v;
            }
            let v = b[c];
            b[r] -= f * v;
        }
    }
    for r in (0..k).rev() {
        let mut s = b[r];
        for cc in r + 1..k {
            s -= m[r * k + cc] * b[cc];
        }
        b[r] = s / m[r * k + r];
    }
    b
}

// ---------------------------------------------------------------------------
// Dual-number Jacobians and the comparison.

/// `(fx, fu)` row-major by one pass of `N`-wide dual numbers (`N ≥ n + p`).
fn dual_jacobians_n<const N: usize>(g: &Generic, x: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (n, p) = (x.len(), u.len());
    assert!(n + p <= N);
    let xd: Vec<DualSVec64<N>> = (0..n)
        .map(|j| DualSVec64::<N>::from_re(x[j]).derivative(j))
        .collect();
    let ud: Vec<DualSVec64<N>> = (0..p)
        .map(|j| DualSVec64::<N>::from_re(u[j]).derivative(n + j))
        .collect();
    let out = g.f(&xd, &ud);
    let (mut fx, mut fu) = (vec![0.0; n * n], vec![0.0; n * p]);
    for (i, o) in out.iter().enumerate() {
        if let Some(e) = &o.eps.0 {
            for j in 0..n {
                fx[i * n + j] = e[j];
            }
            for j in 0..p {
                fu[i * p + j] = e[n + j];
            }
        }
    }
    (fx, fu)
}

/// [`dual_jacobians_n`] with the narrowest of a few widths.
fn dual_jacobians(g: &Generic, x: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
    match x.len() + u.len() {
        0..=8 => dual_jacobians_n::<8>(g, x, u),
        9..=16 => dual_jacobians_n::<16>(g, x, u),
        17..=24 => dual_jacobians_n::<24>(g, x, u),
        25..=48 => dual_jacobians_n::<48>(g, x, u),
        w => panic!("{w} variables: add a wider case"),
    }
}

/// Largest error of `ours` against `lib` (the library's), each entry
/// relative to the larger of its own size and the largest of its block
/// (`θ̇`, `θ̈`, `ȧ` for k segments), so that a component that cancels to
/// near zero is measured on the scale of its neighbours.
fn value_error(lib: &[f64], ours: &[f64], k: usize) -> f64 {
    let blocks = [0..k, k..2 * k, 2 * k..lib.len()];
    let mut worst = 0.0f64;
    for b in blocks {
        let scale = lib[b.clone()].iter().fold(1e-300f64, |s, v| s.max(v.abs()));
        for i in b {
            assert!(ours[i].is_finite() && lib[i].is_finite());
            worst = worst.max((lib[i] - ours[i]).abs() / lib[i].abs().max(scale));
        }
    }
    worst
}

/// Largest error of a Jacobian (row-major, `cols` columns), each entry
/// relative to the larger of its own size and its row's largest entry
/// (the size of the terms that it is the rounding of).
fn jacobian_error(lib: &[f64], ours: &[f64], cols: usize) -> f64 {
    let mut worst = 0.0f64;
    for (rl, ro) in lib.chunks(cols).zip(ours.chunks(cols)) {
        let row = rl.iter().fold(1e-300f64, |s, v| s.max(v.abs()));
        for (a, b) in rl.iter().zip(ro) {
            assert!(a.is_finite() && b.is_finite(), "{a} vs {b}");
            worst = worst.max((a - b).abs() / a.abs().max(row));
        }
    }
    worst
}

/// The errors of the values and of the Jacobians at one point.
fn errors(model: &MuscleChain, g: &Generic, x: &[f64], u: &[f64]) -> (f64, f64) {
    let (n, p) = (model.state_dim(), model.control_dim());
    assert_eq!((x.len(), u.len()), (n, p));
    let mut f = vec![f64::NAN; n];
    model.derivative(x, u, &mut f).unwrap();
    let value = value_error(&f, &g.f(x, u), g.k());
    let (mut fx, mut fu) = (vec![f64::NAN; n * n], vec![f64::NAN; n * p]);
    model.jacobians(x, u, &mut fx, &mut fu).unwrap();
    let (gx, gu) = dual_jacobians(g, x, u);
    let jac = jacobian_error(&fx, &gx, n).max(jacobian_error(&fu, &gu, p));
    (value, jac)
}

/// The running largest errors over a set of points.
#[derive(Default)]
struct Worst {
    points: usize,
    value: f64,
    jacobian: f64,
}

impl Worst {
    /// Checks one point against the tolerances.
    fn check(&mut self, model: &MuscleChain, g: &Generic, x: &[f64], u: &[f64], what: &str) {
        let (value, jac) = errors(model, g, x, u);
        assert!(
            value <= VALUE_TOL,
            "{what}: values differ by {value:e} (relative) at x = {x:?}, u = {u:?}"
        );
        assert!(
            jac <= JACOBIAN_TOL,
            "{what}: Jacobians differ by {jac:e} (relative) at x = {x:?}, u = {u:?}"
        );
        self.points += 1;
        self.value = self.value.max(value);
        self.jacobian = self.jacobian.max(jac);
    }

    fn report(&self, what: &str) {
        println!(
            "{what}: {} points, largest relative error of the values {:.1e}, of the Jacobians {:.1e}",
            self.points, self.value, self.jacobian
        );
    }
}

// ---------------------------------------------------------------------------
// Points and models.

/// Curves for random model `case`: the paper's (default or every constant
/// scaled by a random factor in [0.97, 1.03]) or De Groote's (default,
/// OpenSim's, or scaled), with a random `v_max`.
fn random_curves(rng: &mut Rng, case: usize) -> Curves {
    match case % 5 {
        0 => Curves::Paper(TensionParams::default()),
        1 => {
            let mut t = TensionParams::default();
            for f in &TensionParams::FIELDS {
                let v = f.get(&t)[0] * rng.uniform(0.97, 1.03);
                f.set(&mut t, &[v]).unwrap();
            }
            Curves::Paper(t)
        }
        2 => Curves::DeGroote {
            curves: DeGrooteCurves::default(),
            max_velocity: 10.0,
        },
        3 => Curves::DeGroote {
            curves: DeGrooteCurves::opensim(),
            max_velocity: rng.uniform(6.0, 14.0),
        },
        _ => {
            // (the tendon constants c1 … kT are unused by the rigid tendon)
            let mut c = DeGrooteCurves::default();
            for f in &DeGrooteCurves::FIELDS {
                let v = f.get(&c)[0] * rng.uniform(0.97, 1.03);
                f.set(&mut c, &[v]).unwrap();
            }
            Curves::DeGroote {
                curves: c,
                max_velocity: rng.uniform(6.0, 14.0),
            }
        }
    }
}

/// Checks `points` random points (one of them at rest) of `model`.
fn check_model(rng: &mut Rng, model: &MuscleChain, points: usize, worst: &mut Worst, what: &str) {
    let g = Generic::new(model.params());
    // the recomputed length mapping is the library's
    for _ in 0..3 {
        let (x, _) = random_chain_point(rng, model, false);
        let theta = &x[..g.k()];
        let (a, b) = (model.lengths(theta), g.lengths(theta));
        for (p, q) in a.iter().zip(&b) {
            assert!((p - q).abs() <= 1e-13, "{what}: lengths {a:?} vs {b:?}");
        }
    }
    for n in 0..points {
        let (x, u) = random_chain_point(rng, model, n == 0);
        worst.check(model, &g, &x, &u, what);
    }
}

#[test]
fn random_muscle_chains_have_the_dual_number_jacobians() {
    let start = std::time::Instant::now();
    let mut rng = Rng(2016);
    let mut total = Worst::default();
    for k in 1..=3 {
        let mut worst = Worst::default();
        for case in 0..30 {
            let p = 1 + (case * 3 + k) % 8;
            let curves = random_curves(&mut rng, case);
            let model = random_muscle_chain(&mut rng, k, p, curves);
            let what = format!("{k} segments, case {case} ({p} muscles, {curves:?})");
            check_model(&mut rng, &model, 5, &mut worst, &what);
        }
        worst.report(&format!("random chains of {k} segments (30 models)"));
        total.points += worst.points;
        total.value = total.value.max(worst.value);
        total.jacobian = total.jacobian.max(worst.jacobian);
    }
    total.report("random chains, all");
    println!("{:.3} s", start.elapsed().as_secs_f64());
}

fn models_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

#[test]
fn the_papers_arm_and_the_shipped_models_have_the_dual_number_jacobians() {
    let start = std::time::Instant::now();
    let mut rng = Rng(2004);
    let paper = MuscleChain::new(MuscleChainParams::from_paper(
        &ArmParams::default(),
        &MuscleParams::default(),
    ))
    .unwrap();
    let mut worst = Worst::default();
    check_model(&mut rng, &paper, 60, &mut worst, "the paper's arm as data");
    worst.report("the paper's arm (from_paper)");
    for file in ["paper_arm.json", "elbow.json", "three_segment_arm.json"] {
        let loaded = ModelFile::from_path(models_dir().join(file))
            .unwrap()
            .build()
            .unwrap();
        let Model::Muscles(model) = loaded else {
            panic!("{file}: a muscle model")
        };
        let mut worst = Worst::default();
        check_model(&mut rng, &model, 40, &mut worst, file);
        worst.report(file);
    }
    println!("{:.3} s", start.elapsed().as_secs_f64());
}

/// The check can fail: a generic model one part in 10⁶ off in one
/// segment's inertia, or in one moment arm's constant part, is caught.
#[test]
fn the_check_catches_a_slightly_different_model() {
    let mut rng = Rng(7);
    let model = random_muscle_chain(&mut rng, 3, 6, Curves::Paper(TensionParams::default()));
    let good = Generic::new(model.params());
    let (mut x, u) = random_chain_point(&mut rng, &model, false);
    // every muscle active (at a = 0 the paper's T and its derivatives are 0)
    for i in 0..6 {
        x[6 + i] = 0.2 + 0.1 * i as f64;
    }
    let (value, jac) = errors(&model, &good, &x, &u);
    assert!(value <= VALUE_TOL && jac <= JACOBIAN_TOL);
    let mut bad = Generic::new(model.params());
    bad.segments[1].inertia *= 1.0 + 1e-6;
    let (value, jac) = errors(&model, &bad, &x, &u);
    assert!(
        value > 1e3 * VALUE_TOL && jac > 10.0 * JACOBIAN_TOL,
        "{value:e} {jac:e}"
    );
    let mut bad = Generic::new(model.params());
    match &mut bad.muscles[0].arms[0].1 {
        ArmForm::Cosine { a, .. } => *a *= 1.0 + 1e-6,
        ArmForm::Polynomial { p, .. } => p[0] *= 1.0 + 1e-6,
    }
    let (value, jac) = errors(&model, &bad, &x, &u);
    assert!(
        value > 1e3 * VALUE_TOL && jac > 10.0 * JACOBIAN_TOL,
        "{value:e} {jac:e}"
    );
}
