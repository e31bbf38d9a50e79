//! Model files: the paper's arm loaded from `models/paper_arm.json` is the
//! hand-written `MuscleArm` (the same parameters, so the same dynamics and
//! Jacobians to 1e-12); the shipped elbow and 3-segment arm load, have exact
//! Jacobians and reach a target; every malformed file is an error naming
//! the field.

use crate::common;

use biomech_models::model_file::{Model, ModelFile};
use biomech_models::muscle_chain::MuscleChainParams;
use biomech_models::{load, ArmParams, MuscleArm, MuscleParams};
use common::{check_jacobians, Rng};
use ilqr_core::{solve, Bounds, ContinuousDynamics, Euler, Options, Problem, QuadraticCost};

fn models_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

#[test]
fn the_papers_arm_file_is_the_hand_written_muscle_arm() {
    let file = ModelFile::from_path(models_dir().join("paper_arm.json")).unwrap();
    let (arm, muscles) = (ArmParams::default(), MuscleParams::default());
    assert_eq!(
        file.muscle_chain().unwrap(),
        MuscleChainParams::from_paper(&arm, &muscles)
    );
    let Model::Muscles(loaded) = file.build().unwrap() else {
        panic!("a muscle model")
    };
    let paper = MuscleArm::new(arm, muscles).unwrap();
    let mut rng = Rng(2);
    for _ in 0..100 {
        let mut x = [0.0; 10];
        for (i, v) in x.iter_mut().enumerate() {
            *v = match i {
                0 | 1 => rng.uniform(0.0, 2.5),
                2 | 3 => rng.uniform(-2.0, 2.0),
                _ => rng.uniform(0.0, 1.0),
            };
        }
        let u: Vec<f64> = (0..6).map(|_| rng.uniform(0.0, 1.0)).collect();
        let (mut a, mut b) = ([0.0; 10], [0.0; 10]);
        loaded.derivative(&x, &u, &mut a).unwrap();
        paper.derivative(&x, &u, &mut b).unwrap();
        let (mut fa, mut ua) = (vec![0.0; 100], vec![0.0; 60]);
        let (mut fb, mut ub) = (vec![0.0; 100], vec![0.0; 60]);
        loaded.jacobians(&x, &u, &mut fa, &mut ua).unwrap();
        paper.jacobians(&x, &u, &mut fb, &mut ub).unwrap();
        for (p, q) in a
            .iter()
            .chain(&fa)
            .chain(&ua)
            .zip(b.iter().chain(&fb).chain(&ub))
        {
            assert!((p - q).abs() <= 1e-12 * q.abs().max(1.0), "{p} vs {q}");
        }
    }
}

/// A reach of `model` from rest at `theta0` to `target` in 0.5 s: the
/// paper's cost (terminal posture, r = 1e-4 on the controls), controls in
/// [0, 1] for muscles.
fn reach(model: Model, theta0: &[f64], target: &[f64]) -> ilqr_core::Solution {
    let (n, m, k) = (model.state_dim(), model.control_dim(), model.joints());
    let muscles = matches!(model, Model::Muscles(_));
    let dt = 0.01;
    let mut qf = vec![0.0; n];
    qf[..k].fill(1.0);
    let mut xt = vec![0.0; n];
    xt[..k].copy_from_slice(target);
    let cost = QuadraticCost::diagonal(&vec![0.0; n], &vec![1e-4; m], &qf, &xt, dt).unwrap();
    let mut x0 = vec![0.0; n];
    x0[..k].copy_from_slice(theta0);
    let mut problem = Problem::new(Euler::new(model, dt).unwrap(), cost, x0, 50).unwrap();
    if muscles {
        problem = problem
            .with_bounds(Bounds::new(vec![0.0; m], vec![1.0; m]).unwrap())
            .unwrap();
    }
    let u0 = vec![if muscles { 0.1 } else { 0.0 }; 50 * m];
    solve(&problem, Some(&u0), &Options::default()).unwrap()
}

#[test]
fn the_shipped_elbow_and_three_segment_arm_load_and_reach() {
    let mut rng = Rng(8);
    for (file, theta0, target) in [
        ("elbow.json", vec![0.5], vec![1.5]),
        (
            "three_segment_arm.json",
            vec![0.2, 0.5, 0.0],
            vec![1.0, 1.5, 0.3],
        ),
    ] {
        let model = load(models_dir().join(file)).unwrap();
        let (n, m, k) = (model.state_dim(), model.control_dim(), model.joints());
        assert_eq!(n, 2 * k + m, "{file}");
        for _ in 0..5 {
            let mut x = vec![0.0; n];
            for j in 0..k {
                x[j] = rng.uniform(0.3, 2.0) * if j == 2 { 0.5 } else { 1.0 };
                x[k + j] = rng.uniform(-1.0, 1.0);
            }
            for i in 0..m {
                x[2 * k + i] = rng.uniform(0.05, 0.9);
            }
            let u: Vec<f64> = (0..m).map(|i| (x[2 * k + i] + 0.2).min(1.0)).collect();
            check_jacobians(&model, &x, &u, 1e-5, 1e-5);
        }
        let sol = reach(model, &theta0, &target);
        let miss = (0..k)
            .map(|j| (sol.final_state()[j] - target[j]).abs())
            .fold(0.0, f64::max);
        println!(
            "{file}: {:?} in {} iterations, cost {:.4e}, miss {miss:.2e} rad",
            sol.status, sol.iterations, sol.cost
        );
        assert!(sol.status.is_converged(), "{file}: {:?}", sol.status);
        assert!(miss < 0.05, "{file}: misses the target by {miss} rad");
    }
}

/// A small valid file, one edit away from each malformed one.
const ELBOW: &str = r#"{"segments": [{"mass": 1.0, "length": 0.33, "com": 0.16, "inertia": 0.045}],
 "viscosity": [[0.05]], "joint_range": [[0.0, 3.0]],
 "muscles": [
  {"name": "flexor", "moment_arms": [{"joint": 0, "a": 0.03, "b": -0.011, "c": 1.9}],
   "max_force": 572.4, "length_at_min": 1.1, "length_at_max": 0.6},
  {"name": "extensor", "moment_arms": [{"joint": 0, "a": -0.019}],
   "max_force": 445.2, "length_at_min": 0.8, "length_at_max": 1.25}]}"#;

#[test]
fn malformed_files_name_the_field() {
    assert!(ModelFile::from_json(ELBOW).unwrap().build().is_ok());
    let cases = [
        (r#""mass": 1.0"#, r#""mas": 1.0"#, "mas"),
        (r#""com": 0.16, "#, "", "segments[0]: missing field `com`"),
        (
            r#""joint": 0, "a": -0.019"#,
            r#""joint": 3, "a": -0.019"#,
            "muscles[1].moment_arms[0].joint (muscle \"extensor\"): joint 3 does not exist",
        ),
        (
            r#""max_force": 572.4"#,
            r#""max_force": -572.4"#,
            "muscles[0].max_force (muscle \"flexor\"): must be non-negative, got -572.4",
        ),
        (
            r#"[[0.0, 3.0]]"#,
            r#"[[4.0, 3.0]]"#,
            "joint_range[0]: the lower end 4.0 must be below the upper end 3.0",
        ),
        (r#"[[0.05]]"#, r#"[[0.05, 0.0]]"#, "viscosity: must be 1 rows"),
        (
            r#""max_force": 445.2"#,
            r#""max_force": 445.2, "pcsa": 3.0"#,
            "muscles[1] (muscle \"extensor\"): give exactly one of max_force and pcsa, got both",
        ),
        (
            r#""length_at_min": 1.1"#,
            r#""length_at_min": "long""#,
            "muscles[0].length_at_min (muscle \"flexor\"): expected a number, got the string \"long\"",
        ),
        (
            r#""name": "flexor""#,
            r#""name": "flexor", "tendon": 1"#,
            "muscles[0] (muscle \"flexor\"): unknown field `tendon`, expected one of `name`",
        ),
        (
            r#""inertia": 0.045"#,
            r#""inertia": 0.001"#,
            "segments[0].inertia: 0.001 (about the proximal joint) must exceed mass · com² = 0.0256",
        ),
        (
            r#""joint_range": [[0.0, 3.0]],"#,
            r#""joint_range": [[0.0, 3.0]], "t_act": -1,"#,
            "model file: t_act: must be positive, got -1.0",
        ),
        (
            r#""a": -0.019"#,
            r#""a": -0.019, "polynomial": [0.01]"#,
            "muscles[1].moment_arms[0] (muscle \"extensor\"): the moment arm at joint 0 gives both",
        ),
        (r#""a": -0.019"#, r#""b": -0.019"#, "needs \"a\""),
        (
            r#""a": -0.019"#,
            r#""polynomial": [-0.02, 0, 0, 0, 0, 0, 1e-4]"#,
            "muscles[1].moment_arms[0].polynomial (muscle \"extensor\"): a polynomial needs 1 to 6 coefficients, got 7",
        ),
        (
            r#""a": -0.019"#,
            r#""polynomial": []"#,
            "a polynomial needs 1 to 6",
        ),
        (
            r#""length_at_min": 0.8, "length_at_max": 1.25"#,
            r#""length_at_min": 0.8"#,
            "give either length_at_min and length_at_max",
        ),
        (
            r#""length_at_min": 0.8, "length_at_max": 1.25"#,
            r#""length_at_min": 0.8, "length_at_max": 1.25, "length_at_zero": 0.3"#,
            "give either",
        ),
        (
            r#""length_at_min": 0.8, "length_at_max": 1.25"#,
            r#""optimal_fiber_length": 0.0, "tendon_slack_length": 0.1, "length_at_zero": 0.3"#,
            "muscles[1].optimal_fiber_length (muscle \"extensor\"): must be positive, got 0.0",
        ),
        (
            r#""length_at_min": 0.8, "length_at_max": 1.25"#,
            r#""optimal_fiber_length": 0.1, "tendon_slack_length": 0.3, "length_at_zero": 0.3"#,
            "muscles[1].tendon_slack_length (muscle \"extensor\"): 0.3 m leaves no fibre with the \
             joints at the lower ends of their ranges, where the muscle–tendon length is 0.3 m",
        ),
    ];
    for (from, to, what) in cases {
        assert!(
            ELBOW.contains(from),
            "the test's edit {from:?} does not apply"
        );
        let text = ELBOW.replacen(from, to, 1);
        let e = ModelFile::from_json(&text)
            .and_then(|f| f.build())
            .unwrap_err();
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
    let e = load(models_dir().join("missing.json")).unwrap_err();
    assert!(e.to_string().contains("missing.json"), "{e}");
}

/// Polynomial moment arms and a muscle given by its tendon geometry load
/// into the model built from the same numbers by hand.
#[test]
fn polynomial_arms_and_tendon_geometry_load() {
    use biomech_models::muscle_chain::{Arm, MuscleChain, TendonGeometry};
    let text = ELBOW
        .replacen(
            r#""a": 0.03, "b": -0.011, "c": 1.9"#,
            r#""polynomial": [0.02, 0.008, -0.002]"#,
            1,
        )
        .replacen(
            r#""length_at_min": 0.8, "length_at_max": 1.25"#,
            r#""optimal_fiber_length": 0.12, "tendon_slack_length": 0.15, "length_at_zero": 0.2"#,
            1,
        );
    let file = ModelFile::from_json(&text).unwrap();
    let params = file.muscle_chain().unwrap();
    let flexor = &params.muscles[0];
    assert_eq!(
        flexor.moment_arms,
        vec![(0, Arm::Polynomial(vec![0.02, 0.008, -0.002]))]
    );
    let extensor = &params.muscles[1];
    let expect = TendonGeometry {
        optimal_fiber_length: 0.12,
        tendon_slack_length: 0.15,
        length_at_zero: 0.2,
    }
    .range(&extensor.moment_arms, &[(0.0, 3.0)]);
    // L_MT = 0.2 + 0.019 θ: (0.2 − 0.15) / 0.12 at 0, (0.257 − 0.15) / 0.12 at 3
    assert!((expect.0 - 0.05 / 0.12).abs() < 1e-12);
    assert!((expect.1 - 0.107 / 0.12).abs() < 1e-12);
    assert_eq!((extensor.length_at_min, extensor.length_at_max), expect);
    let model = MuscleChain::new(params).unwrap();
    // the extensor's normalised length follows its geometry at any angle
    let l = model.lengths(&[1.7]);
    assert!((l[1] - (0.2 + 0.019 * 1.7 - 0.15) / 0.12).abs() < 1e-12);
    check_jacobians(&model, &[1.1, 0.4, 0.3, 0.6], &[0.8, 0.1], 1e-5, 1e-5);
}

/// Issue 34, item 6: an error names what the file says — the field as its
/// path in the file, the value cut to a few dozen characters, numbers short
/// — and never a field the file does not give or JSON the user did not
/// write.
#[test]
fn errors_name_the_field_the_file_gives() {
    /// The edits of [`ELBOW`], the message expected, strings it must not have.
    type Case<'a> = (&'a [(&'a str, &'a str)], &'a str, &'a [&'a str]);
    let edits: &[Case] = &[
        // NaN and infinities (as Python's json writes them), and a number
        // beyond f64: the field, not a column of text
        (
            &[(r#""mass": 1.0"#, r#""mass": NaN"#)],
            "model file: segments[0].mass: must be a finite number, got NaN",
            &["column"],
        ),
        (
            &[(r#""a": -0.019"#, r#""a": -Infinity"#)],
            "muscles[1].moment_arms[0].a (muscle \"extensor\"): must be a finite number, got \
             -Infinity",
            &["column"],
        ),
        (
            &[(r#""length_at_max": 0.6"#, r#""length_at_max": 1e999"#)],
            "muscles[0].length_at_max (muscle \"flexor\"): must be a finite number, got 1e999",
            &["column"],
        ),
        // a negative PCSA or specific tension is theirs, not max_force's
        (
            &[(r#""max_force": 572.4"#, r#""pcsa": -3.0"#)],
            "muscles[0].pcsa (muscle \"flexor\"): must be non-negative, got -3.0",
            &["max_force"],
        ),
        (
            &[
                (r#""max_force": 572.4"#, r#""pcsa": 18.0"#),
                (r#""viscosity""#, r#""specific_tension": -31.8, "viscosity""#),
            ],
            "model file: specific_tension: must be positive, got -31.8",
            &["max_force"],
        ),
        // tendon geometry: the slack length given, not length_at_min
        (
            &[(
                r#""length_at_min": 0.8, "length_at_max": 1.25"#,
                r#""optimal_fiber_length": 0.1, "tendon_slack_length": 0.35, "length_at_zero": 0.3"#,
            )],
            "muscles[1].tendon_slack_length (muscle \"extensor\"): 0.35 m leaves no fibre with the \
             joints at the lower ends of their ranges, where the muscle–tendon length is 0.3 m",
            &["length_at_min"],
        ),
        // lengths too far apart for the excursion: theirs, not the moment arms'
        (
            &[(r#""length_at_max": 1.25"#, r#""length_at_max": 1e308"#)],
            "muscles[1].length_at_max (muscle \"extensor\"): the normalised lengths 0.8 and 1e308 \
             L0 over an excursion of -0.057 m give a length map whose slope is not finite",
            &["moment_arms"],
        ),
        // a huge mass: its numbers short
        (
            &[(r#""mass": 1.0"#, r#""mass": 1e308"#)],
            "segments[0].inertia: 0.045 (about the proximal joint) must exceed mass · com² = \
             2.56e306",
            &["000000"],
        ),
        // a mistyped value: the field, not a line and column
        (
            &[(r#""name": "flexor""#, r#""name": 5"#)],
            "model file: muscles[0].name: expected a string, got 5",
            &["line"],
        ),
    ];
    let mut wrong = Vec::new();
    for (edits, expected, absent) in edits {
        let mut text = ELBOW.to_string();
        for (from, to) in edits.iter() {
            assert!(
                text.contains(from),
                "the test's edit {from:?} does not apply"
            );
            text = text.replacen(from, to, 1);
        }
        let e = ModelFile::from_json(&text)
            .and_then(|f| f.build())
            .unwrap_err()
            .to_string();
        let short: String = e.chars().take(300).collect();
        if !e.contains(expected) || absent.iter().any(|a| e.contains(a)) || e.len() >= 300 {
            wrong.push(format!(
                "expected {expected:?}, not {absent:?}, got\n  {short}"
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// Issue 34, item 6: a value of 10 MB, a 10 MB muscle name or unknown field
/// make messages of a few hundred characters at most, quoting 40 of them.
#[test]
fn errors_quote_a_few_dozen_characters_of_a_value() {
    let long = "x".repeat(10_000_000);
    for (from, to) in [
        (r#""max_force": 572.4"#, format!(r#""max_force": "{long}""#)),
        (
            r#""name": "flexor""#,
            format!(r#""name": "{long}", "pcsa": -1.0"#),
        ),
        (
            r#""name": "flexor""#,
            format!(r#""name": "flexor", "{long}": 1"#),
        ),
        (r#""curves": "paper""#, format!(r#""curves": "{long}""#)),
    ] {
        let text = ELBOW
            .replacen("\"viscosity\"", "\"curves\": \"paper\", \"viscosity\"", 1)
            .replacen(from, &to, 1);
        let e = ModelFile::from_json(&text)
            .and_then(|f| f.build())
            .unwrap_err()
            .to_string();
        assert!(e.len() < 400, "{} characters: {}…", e.len(), &e[..400]);
        assert!(
            e.contains(&format!("\"{}\"…", &long[..40]))
                || e.contains(&format!("`{}…`", &long[..40])),
            "the value is not quoted: {e}"
        );
    }
}

/// Issue 34, item 6: the whole file — a byte-order mark is skipped, invalid
/// UTF-8 and a top level that is not an object say so, and every error of
/// a file on disk names the file.
#[test]
fn whole_file_errors_say_what_is_wrong_and_name_the_file() {
    let bom = format!("\u{feff}{ELBOW}");
    assert!(ModelFile::from_json(&bom).unwrap().build().is_ok());
    let e = ModelFile::from_json(&format!("[{ELBOW}]"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("model file: the file must be a JSON object with the fields `name`, "),
        "{e}"
    );
    assert!(e.ends_with("got an array of 1 values"), "{e}");

    let dir = std::env::temp_dir().join(format!("biomech-model-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    let mut with_bom = b"\xEF\xBB\xBF".to_vec();
    with_bom.extend_from_slice(ELBOW.as_bytes());
    assert!(load(write("bom.json", &with_bom)).is_ok());
    // a Latin-1 "é" in the second muscle's name, line 6
    let latin1 = ELBOW.replacen("\"extensor\"", "\"ext\u{e9}nsor\"", 1);
    let latin1 = latin1.replacen('\u{e9}', "\u{1}", 1).into_bytes();
    let latin1: Vec<u8> = latin1
        .into_iter()
        .map(|b| if b == 1 { 0xe9 } else { b })
        .collect();
    let e = load(write("latin1.json", &latin1)).unwrap_err().to_string();
    assert!(e.contains("latin1.json"), "{e}");
    assert!(
        e.contains("is not UTF-8 text: byte 0xe9 at line 6 column 16"),
        "{e}"
    );
    let e = load(write("list.json", format!("[{ELBOW}]").as_bytes()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("list.json: the file must be a JSON object"),
        "{e}"
    );
    let e = load(write(
        "nan.json",
        ELBOW.replacen("0.33", "NaN", 1).as_bytes(),
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("nan.json: segments[0].length: must be a finite number, got NaN"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
