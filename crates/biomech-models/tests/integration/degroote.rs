//! The De Groote et al. (2016) curves against their published closed forms
//! (written out again here, generic over `num_dual::DualNum` so that the
//! same code gives values, first and second derivatives), against values
//! tabulated from an independent evaluation, against the landmarks that
//! OpenSim's `testDeGrooteFregly2016Muscle.cpp` checks for its constants,
//! and against central differences; the inverses as round trips.

use biomech_models::{BiomechError, DeGrooteCurves};
use num_dual::{second_derivative, DualNum};

/// The closed forms of the supplement (with the squared denominator of the
/// Gaussian-like terms), written from the formulas, not from the library.
struct ClosedForms(DeGrooteCurves);

impl ClosedForms {
    fn gauss<D: DualNum<Primitive = f64> + Copy>(l: D, b1: f64, b2: f64, b3: f64, b4: f64) -> D {
        let num = (l - b2) * (l - b2);
        let den = (l * b4 + b3) * (l * b4 + b3);
        (num / den * -0.5).exp() * b1
    }
    fn f_l<D: DualNum<Primitive = f64> + Copy>(&self, l: D) -> D {
        let c = &self.0;
        Self::gauss(l, c.b11, c.b21, c.b31, c.b41)
            + Self::gauss(l, c.b12, c.b22, c.b32, c.b42)
            + Self::gauss(l, c.b13, c.b23, c.b33, c.b43)
    }
    fn f_pe<D: DualNum<Primitive = f64> + Copy>(&self, l: D) -> D {
        let c = &self.0;
        ((l - 1.0) * (c.k_pe / c.e0)).exp_m1() / c.k_pe.exp_m1()
    }
    fn f_v<D: DualNum<Primitive = f64> + Copy>(&self, v: D) -> D {
        let c = &self.0;
        let x = v * c.d2 + c.d3;
        (x + (x * x + 1.0).sqrt()).ln() * c.d1 + c.d4
    }
    fn f_t<D: DualNum<Primitive = f64> + Copy>(&self, l: D) -> D {
        let c = &self.0;
        ((l - c.c2) * c.k_t).exp() * c.c1 - c.c3
    }
}

fn grid(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect()
}

type Curve = fn(&DeGrooteCurves, f64) -> (f64, f64, f64);

/// Each curve: name, library `(f, f', f'')`, domain.
fn curves() -> [(&'static str, Curve, f64, f64); 4] {
    [
        (
            "f_L",
            DeGrooteCurves::active_force_length_derivatives,
            0.3,
            1.8,
        ),
        (
            "f_PE",
            DeGrooteCurves::passive_force_length_derivatives,
            0.5,
            1.8,
        ),
        ("f_V", DeGrooteCurves::force_velocity_derivatives, -1.0, 1.0),
        (
            "f_T",
            DeGrooteCurves::tendon_force_length_derivatives,
            0.95,
            1.1,
        ),
    ]
}

fn closed_form(name: &str, c: &ClosedForms, x: f64) -> (f64, f64, f64) {
    match name {
        "f_L" => second_derivative(|l| c.f_l(l), x),
        "f_PE" => second_derivative(|l| c.f_pe(l), x),
        "f_V" => second_derivative(|v| c.f_v(v), x),
        "f_T" => second_derivative(|l| c.f_t(l), x),
        _ => unreachable!(),
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

#[test]
fn tabulated_values_match_the_published_closed_forms() {
    let c = DeGrooteCurves::default();
    let cf = ClosedForms(c);
    // an independent evaluation of the closed forms with the supplement's
    // constants (Python, `math`), to 12 decimals
    type Value = fn(&DeGrooteCurves, f64) -> f64;
    type Row = (&'static str, Value, &'static [(f64, f64)]);
    let table: [Row; 4] = [
        (
            "f_L",
            DeGrooteCurves::active_force_length,
            &[
                (0.5, 0.053754354101),
                (0.8, 0.834842913280),
                (1.0, 0.999333476322),
                (1.2, 0.792522037879),
                (1.5, 0.224298922737),
            ],
        ),
        (
            "f_V",
            DeGrooteCurves::force_velocity,
            &[
                (-1.0, 0.012081678112),
                (-0.5, 0.243833629420),
                (0.0, 1.002320622549),
                (0.5, 1.585000390284),
                (1.0, 1.788909960300),
            ],
        ),
        (
            "f_PE",
            DeGrooteCurves::passive_force_length,
            &[
                (0.8, -0.013739333567),
                (1.0, 0.0),
                (1.3, 0.119202922022),
                (1.6, 1.0),
            ],
        ),
        (
            "f_T",
            DeGrooteCurves::tendon_force_length,
            &[
                (0.98, -0.131688927127),
                (1.0, -0.011750756678),
                (1.02, 0.229775058793),
                (1.04, 0.716148323622),
                (1.06, 1.695583802512),
            ],
        ),
    ];
    for (name, f, points) in table {
        for &(x, expected) in points {
            let got = f(&c, x);
            assert!(
                (got - expected).abs() < 1e-12,
                "{name}({x}) = {got}, tabulated {expected}"
            );
            let formula = closed_form(name, &cf, x).0;
            assert!(
                (got - formula).abs() < 1e-14,
                "{name}({x}) = {got}, closed form {formula}"
            );
        }
    }
}

// d1 = −0.318 is the published constant, not an approximation of −1/π.
#[allow(clippy::approx_constant)]
#[test]
fn published_landmarks() {
    let c = DeGrooteCurves::default();
    // f_PE(1) = 0 exactly; f_PE(1 + e0) = 1 up to the rounding of 1 + e0 − 1
    // (0.6000000000000001, a few ulps off 1)
    assert_eq!(c.passive_force_length(1.0), 0.0);
    assert!((c.passive_force_length(1.0 + c.e0) - 1.0).abs() < 4e-15);
    // f_V(0) = d1 asinh(d3) + d4 ≈ 1.0023, f_V(−1) ≈ 0.0121 (shortening)
    let fv0 = -0.318 * (-0.374f64 + (0.374f64 * 0.374 + 1.0).sqrt()).ln() + 0.886;
    assert!((c.force_velocity(0.0) - fv0).abs() < 1e-15);
    assert!((fv0 - 1.0).abs() < 3e-3);
    assert!(c.force_velocity(-1.0) > 0.0 && c.force_velocity(-1.0) < 0.013);
    // f_T(1) = c1 exp(kT · 0.005) − c3 ≈ −0.01175
    let ft1 = 0.2 * (35.0f64 * 0.005).exp() - 0.25;
    assert!((c.tendon_force_length(1.0) - ft1).abs() < 1e-15);
    assert!((ft1 + 0.01175).abs() < 1e-5);
    // f_L peaks near 1 at l_opt
    assert!((c.active_force_length(1.0) - 1.0).abs() < 1e-3);
}

#[test]
fn opensim_constants_meet_the_landmarks_of_opensims_tests() {
    // the checks of opensim-core's testDeGrooteFregly2016Muscle.cpp,
    // "Curve values", for the curves this form shares with OpenSim
    let c = DeGrooteCurves::opensim();
    c.validate().unwrap();
    assert_eq!(c.tendon_force_length(1.0), 0.0);
    assert!((c.tendon_force_length(1.049) - 1.0).abs() < 1e-10);
    assert!((c.active_force_length(1.0) - 1.0).abs() < 1e-12);
    assert!(c.force_velocity(-1.0).abs() < 1e-15);
    assert!((c.force_velocity(0.0) - 1.0).abs() < 1e-15);
    assert!((c.force_velocity(1.0) / 1.794 - 1.0).abs() < 1e-3);
    assert!((c.b33 - 0.353553390593274).abs() < 1e-15);
}

#[test]
fn derivatives_match_dual_numbers() {
    for c in [DeGrooteCurves::default(), DeGrooteCurves::opensim()] {
        let cf = ClosedForms(c);
        for (name, lib, a, b) in curves() {
            for x in grid(a, b, 200) {
                let (f, df, ddf) = lib(&c, x);
                let (g, dg, ddg) = closed_form(name, &cf, x);
                assert!(close(f, g, 1e-12), "{name}({x}): {f} vs {g}");
                assert!(close(df, dg, 1e-12), "{name}'({x}): {df} vs {dg}");
                assert!(close(ddf, ddg, 1e-12), "{name}''({x}): {ddf} vs {ddg}");
            }
        }
    }
}

#[test]
fn derivatives_match_central_differences() {
    let h = 1e-6;
    for c in [DeGrooteCurves::default(), DeGrooteCurves::opensim()] {
        for (name, lib, a, b) in curves() {
            for x in grid(a, b, 97) {
                let (_, df, ddf) = lib(&c, x);
                let (fp, dfp, _) = lib(&c, x + h);
                let (fm, dfm, _) = lib(&c, x - h);
                let fd = (fp - fm) / (2.0 * h);
                let ffd = (dfp - dfm) / (2.0 * h);
                assert!(close(df, fd, 1e-7), "{name}'({x}): {df} vs {fd}");
                assert!(close(ddf, ffd, 1e-7), "{name}''({x}): {ddf} vs {ffd}");
            }
        }
    }
    // the single-derivative methods are the middle of the triples
    let c = DeGrooteCurves::default();
    for x in grid(0.5, 1.5, 10) {
        assert_eq!(
            c.active_force_length_derivative(x),
            c.active_force_length_derivatives(x).1
        );
        assert_eq!(
            c.passive_force_length_derivative(x),
            c.passive_force_length_derivatives(x).1
        );
        assert_eq!(
            c.force_velocity_derivative(x - 1.0),
            c.force_velocity_derivatives(x - 1.0).1
        );
        assert_eq!(
            c.tendon_force_length_derivative(x),
            c.tendon_force_length_derivatives(x).1
        );
    }
}

#[test]
fn inverses_round_trip() {
    for c in [DeGrooteCurves::default(), DeGrooteCurves::opensim()] {
        for v in grid(-1.0, 1.0, 100) {
            let back = c.force_velocity_inverse(c.force_velocity(v));
            assert!((back - v).abs() < 1e-12, "f_V⁻¹(f_V({v})) = {back}");
        }
        for f in grid(0.0, 1.8, 90) {
            let back = c.force_velocity(c.force_velocity_inverse(f));
            assert!((back - f).abs() < 1e-12, "f_V(f_V⁻¹({f})) = {back}");
        }
        for l in grid(0.95, 1.1, 100) {
            let back = c.tendon_force_length_inverse(c.tendon_force_length(l));
            assert!((back - l).abs() < 1e-12, "f_T⁻¹(f_T({l})) = {back}");
        }
        for f in grid(0.0, 5.0, 100) {
            let back = c.tendon_force_length(c.tendon_force_length_inverse(f));
            assert!((back - f).abs() < 1e-12, "f_T(f_T⁻¹({f})) = {back}");
        }
        // below the tendon curve's range there is no length
        assert!(c.tendon_force_length_inverse(-c.c3 - 0.1).is_nan());
    }
}

#[test]
fn curves_are_monotone_where_published_monotone() {
    for c in [DeGrooteCurves::default(), DeGrooteCurves::opensim()] {
        let increasing = |f: &dyn Fn(f64) -> (f64, f64, f64), a: f64, b: f64, what: &str| {
            let xs = grid(a, b, 400);
            for w in xs.windows(2) {
                let (f0, d0, _) = f(w[0]);
                let (f1, _, _) = f(w[1]);
                assert!(f1 > f0 && d0 > 0.0, "{what} not increasing at {}", w[0]);
            }
        };
        increasing(&|v| c.force_velocity_derivatives(v), -1.5, 1.5, "f_V");
        increasing(&|l| c.tendon_force_length_derivatives(l), 0.8, 1.2, "f_T");
        increasing(&|l| c.passive_force_length_derivatives(l), 0.2, 2.0, "f_PE");
        // f_L rises to its peak just past l = 1 and falls after it
        increasing(&|l| c.active_force_length_derivatives(l), 0.45, 1.0, "f_L");
        let falling = |l: f64| {
            let (f, d, dd) = c.active_force_length_derivatives(-l);
            (f, -d, dd)
        };
        increasing(&falling, -1.8, -1.1, "f_L (decreasing)");
    }
}

#[test]
fn validate_rejects_a_nan_constant_naming_it() {
    DeGrooteCurves::default().validate().unwrap();
    for field in DeGrooteCurves::FIELDS {
        let mut c = DeGrooteCurves::default();
        field.set(&mut c, &[f64::NAN]).unwrap();
        match c.validate() {
            Err(BiomechError::InvalidParameter { what, reason }) => {
                assert_eq!(what, format!("degroote.{}", field.name()));
                assert!(reason.contains("NaN"), "{reason}");
            }
            other => panic!("{}: {other:?}", field.name()),
        }
        field.set(&mut c, &[f64::INFINITY]).unwrap();
        assert!(c.validate().is_err(), "{} = inf", field.name());
    }
}

#[test]
fn validate_rejects_degenerate_constants() {
    let cases: [(&str, f64); 7] = [
        ("e0", 0.0),
        ("e0", -0.6),
        ("c1", 0.0),
        ("k_t", -35.0),
        ("k_pe", 0.0),
        ("d1", 0.0),
        ("d2", 0.0),
    ];
    for (name, value) in cases {
        let field = DeGrooteCurves::FIELDS
            .iter()
            .find(|f| f.name() == name)
            .unwrap();
        let mut c = DeGrooteCurves::default();
        field.set(&mut c, &[value]).unwrap();
        match c.validate() {
            Err(BiomechError::InvalidParameter { what, .. }) => {
                assert_eq!(what, format!("degroote.{name}"))
            }
            other => panic!("{name} = {value}: {other:?}"),
        }
    }
}

#[test]
fn fields_table_reads_and_writes_each_field() {
    let default = DeGrooteCurves::default();
    let names: Vec<&str> = DeGrooteCurves::FIELDS.iter().map(|f| f.name()).collect();
    let mut sorted = names.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), 22);
    for (i, field) in DeGrooteCurves::FIELDS.iter().enumerate() {
        assert!(field.shape().is_empty());
        let mut c = default;
        field.set(&mut c, &[100.0 + i as f64]).unwrap();
        assert_eq!(field.get(&c), vec![100.0 + i as f64]);
        for other in DeGrooteCurves::FIELDS
            .iter()
            .filter(|g| g.name() != field.name())
        {
            assert_eq!(
                other.get(&c),
                other.get(&default),
                "{} moved {}",
                field.name(),
                other.name()
            );
        }
        assert!(field.set(&mut c, &[1.0, 2.0]).is_err());
    }
}
