//! Property tests over random model files (issue 34, item 7): valid files
//! of 1–3 segments and 0–8 muscles with every form the schema allows
//! (cosine and polynomial moment arms, forces and PCSAs, operating ranges
//! and tendon geometry, both curve families, the paper's constants, time
//! constants), and the same files made malformed — a value replaced by
//! junk (NaN, ±∞, 1e999, ±1e308, 0, −1, 5e−324, `true`, `null`, strings of
//! up to 5 000 characters, arrays, objects), a field or element removed or
//! repeated, an unknown field (up to 5 000 characters long), the text cut,
//! a byte inserted (invalid UTF-8 too), the whole wrapped in a list.
//!
//! Properties: nothing panics; a valid file builds, with the dimensions of
//! its segments and muscles, and its dynamics and Jacobians evaluate; every
//! error of a malformed file is at most 400 characters and names where it
//! is as a path (`muscles[1].moment_arms[0].joint`) that exists in the file
//! (or, for a missing field, names it at a path that exists), a syntax or
//! encoding error of the text giving its line and column instead.
//!
//! `FUZZ_CASES` sets the number of files (default 150, as ilqr-core's fuzz
//! tests; each is checked valid and with 4 mutations); `FUZZ_SEED` the seed.

use crate::common::Rng;

use std::collections::BTreeMap;
use std::sync::Mutex;

use biomech_models::muscle_chain::Arm;
use biomech_models::{Model, ModelFile, MomentArm, TensionParams};
use ilqr_core::ContinuousDynamics;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use serde_json::{json, Map, Value};

fn cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(150)
}

fn runner() -> TestRunner {
    let seed: u64 = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &bytes))
}

/// Outcomes per kind of file, printed at the end.
static COUNTS: Mutex<BTreeMap<String, usize>> = Mutex::new(BTreeMap::new());

fn count(kind: &str, outcome: &str) {
    *COUNTS
        .lock()
        .unwrap()
        .entry(format!("{kind}: {outcome}"))
        .or_default() += 1;
}

fn check(ok: bool, what: impl FnOnce() -> String) -> Result<(), TestCaseError> {
    if ok {
        Ok(())
    } else {
        Err(TestCaseError::fail(what()))
    }
}

/// The longest error message allowed.
const LONGEST: usize = 400;

fn pick<'a, T>(rng: &mut Rng, of: &'a [T]) -> &'a T {
    &of[(rng.next_u64() % of.len() as u64) as usize]
}

fn coin(rng: &mut Rng) -> bool {
    rng.next_u64().is_multiple_of(2)
}

fn sign(rng: &mut Rng) -> f64 {
    if coin(rng) {
        1.0
    } else {
        -1.0
    }
}

/// A moment arm that keeps its sign over |θ| ≤ 3 (so that the excursion
/// over any joint range is not zero), as the file writes it and as the
/// model reads it.
fn random_arm(rng: &mut Rng, joint: usize) -> (Value, Arm) {
    let a = sign(rng) * rng.uniform(0.005, 0.05);
    match rng.next_u64() % 3 {
        0 => (
            json!({"joint": joint, "a": a}),
            Arm::from(MomentArm::constant(a)),
        ),
        1 => {
            let (b, c) = (rng.uniform(-0.4, 0.4) * a, rng.uniform(0.5, 3.0));
            (
                json!({"joint": joint, "a": a, "b": b, "c": c}),
                Arm::from(MomentArm { a, b, c }),
            )
        }
        _ => {
            let n = 1 + (rng.next_u64() % 6) as usize;
            let p: Vec<f64> = (0..n)
                .map(|q| {
                    if q == 0 {
                        a
                    } else {
                        rng.uniform(-0.1, 0.1) * a.abs() / 3f64.powi(q as i32)
                    }
                })
                .collect();
            (json!({"joint": joint, "polynomial": p}), Arm::Polynomial(p))
        }
    }
}

/// A valid model file of `k` segments and `p` muscles, and the number of
/// joints and muscles it has.
fn random_model(rng: &mut Rng, k: usize, p: usize) -> Value {
    let mut file = Map::new();
    if coin(rng) {
        file.insert(
            "name".into(),
            json!(format!("fuzz model {}", rng.next_u64())),
        );
    }
    let segments: Vec<Value> = (0..k)
        .map(|_| {
            let (mass, length) = (rng.uniform(0.3, 3.0), rng.uniform(0.1, 0.5));
            let com = rng.uniform(0.0, length);
            let inertia = mass * com * com + mass * length * length * rng.uniform(0.02, 0.2);
            json!({"mass": mass, "length": length, "com": com, "inertia": inertia})
        })
        .collect();
    file.insert("segments".into(), Value::Array(segments));
    if coin(rng) {
        let rows: Vec<Vec<f64>> = (0..k)
            .map(|_| (0..k).map(|_| rng.uniform(0.0, 0.1)).collect())
            .collect();
        file.insert("viscosity".into(), json!(rows));
    }
    let ranges: Vec<(f64, f64)> = (0..k)
        .map(|_| {
            let lo = rng.uniform(-1.5, 0.5);
            (lo, lo + rng.uniform(0.3, 2.5))
        })
        .collect();
    file.insert(
        "joint_range".into(),
        json!(ranges.iter().map(|r| [r.0, r.1]).collect::<Vec<_>>()),
    );
    if p == 0 {
        return Value::Object(file);
    }
    let mut muscles = Vec::new();
    let mut pcsa_used = false;
    for i in 0..p {
        let mut m = Map::new();
        let name = match rng.next_u64() % 3 {
            0 => format!("m{i}"),
            1 => format!("müscle «{i}» – flexor"),
            _ => format!("muscle number {i} with a long descriptive name of a hand muscle"),
        };
        m.insert("name".into(), json!(name));
        // a non-empty subset of the joints, in a random order
        let mut joints: Vec<usize> = (0..k).filter(|_| coin(rng)).collect();
        if joints.is_empty() {
            joints.push((rng.next_u64() % k as u64) as usize);
        }
        if coin(rng) {
            joints.reverse();
        }
        let (written, arms): (Vec<Value>, Vec<(usize, Arm)>) = joints
            .iter()
            .map(|&j| {
                let (w, a) = random_arm(rng, j);
                (w, (j, a))
            })
            .unzip();
        m.insert("moment_arms".into(), Value::Array(written));
        if coin(rng) {
            m.insert("max_force".into(), json!(rng.uniform(50.0, 1000.0)));
        } else {
            pcsa_used = true;
            m.insert("pcsa".into(), json!(rng.uniform(2.0, 20.0)));
        }
        if coin(rng) {
            m.insert("length_at_min".into(), json!(rng.uniform(0.6, 1.4)));
            m.insert("length_at_max".into(), json!(rng.uniform(0.6, 1.4)));
        } else {
            // positive fibre lengths at both ends: L_MT(θ) = at_zero − E(θ)
            let excursion = |upper: bool| -> f64 {
                arms.iter()
                    .map(|(j, r)| r.excursion(if upper { ranges[*j].1 } else { ranges[*j].0 }))
                    .sum()
            };
            let (l0, slack) = (rng.uniform(0.05, 0.2), rng.uniform(0.0, 0.3));
            let most = excursion(false).max(excursion(true)).max(0.0);
            let at_zero = slack + most + l0 * rng.uniform(0.5, 1.3);
            m.insert("optimal_fiber_length".into(), json!(l0));
            m.insert("tendon_slack_length".into(), json!(slack));
            m.insert("length_at_zero".into(), json!(at_zero));
        }
        muscles.push(Value::Object(m));
    }
    file.insert("muscles".into(), Value::Array(muscles));
    if pcsa_used && coin(rng) {
        file.insert("specific_tension".into(), json!(rng.uniform(20.0, 40.0)));
    }
    match rng.next_u64() % 3 {
        0 => {}
        1 => {
            file.insert("curves".into(), json!("paper"));
        }
        _ => {
            file.insert("curves".into(), json!("degroote"));
            if coin(rng) {
                file.insert("max_velocity".into(), json!(rng.uniform(5.0, 15.0)));
            }
        }
    }
    if file.get("curves") != Some(&json!("degroote")) && coin(rng) {
        let d = TensionParams::default();
        let mut tension = Map::new();
        for f in TensionParams::FIELDS.iter() {
            if coin(rng) {
                tension.insert(
                    f.name().into(),
                    json!(f.get(&d)[0] * rng.uniform(0.95, 1.05)),
                );
            }
        }
        file.insert("tension".into(), Value::Object(tension));
    }
    for (key, lo, hi) in [("t_act", 0.03, 0.06), ("t_deact", 0.05, 0.09)] {
        if coin(rng) {
            file.insert(key.into(), json!(rng.uniform(lo, hi)));
        }
    }
    Value::Object(file)
}

/// One step into a JSON value: a field or an element.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// Every path in `v` (the root excluded).
fn paths(v: &Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                prefix.push(Step::Key(k.clone()));
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                prefix.push(Step::Index(i));
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn get<'a>(v: &'a Value, path: &[Step]) -> Option<&'a Value> {
    path.iter().try_fold(v, |v, s| match s {
        Step::Key(k) => v.as_object()?.get(k),
        Step::Index(i) => v.as_array()?.get(*i),
    })
}

/// The parent of `path` and the last step, for editing.
fn parent_mut<'a>(v: &'a mut Value, path: &[Step]) -> Option<(&'a mut Value, Step)> {
    let (last, head) = path.split_last()?;
    let mut v = v;
    for s in head {
        v = match s {
            Step::Key(k) => v.as_object_mut()?.get_mut(k)?,
            Step::Index(i) => v.as_array_mut()?.get_mut(*i)?,
        };
    }
    Some((v, last.clone()))
}

/// Junk for a value: its JSON text (not all JSON: NaN and the infinities
/// as Python writes them) and, where it is JSON, the value.
fn junk(rng: &mut Rng) -> (String, Option<Value>) {
    let long = |n: usize| "x".repeat(n);
    let tokens: [&str; 12] = [
        "NaN",
        "Infinity",
        "-Infinity",
        "1e999",
        "-1e999",
        "1e308",
        "-1e308",
        "0",
        "-1",
        "5e-324",
        "2.5",
        "18446744073709551616",
    ];
    let values = [
        json!(true),
        json!(null),
        json!(long(5)),
        json!(long(5000)),
        json!([]),
        json!([1, 2, 3]),
        json!({}),
        json!({"x": 1}),
        json!("paper"),
        json!(-0.0),
        json!(1e15),
        json!([[1.0, 2.0]]),
    ];
    if coin(rng) {
        let t = pick(rng, &tokens).to_string();
        let v = serde_json::from_str(&t).ok();
        (t, v)
    } else {
        let v = pick(rng, &values).clone();
        (v.to_string(), Some(v))
    }
}

/// A mutated file: its text, the value its paths are resolved in (the
/// junk's place holding a string if the junk is not JSON) and the kind of
/// mutation.
struct Mutant {
    text: Vec<u8>,
    value: Option<Value>,
    kind: &'static str,
}

impl Mutant {
    /// Whether the text is not JSON (serde_json says so), and so may have a
    /// syntax error.
    fn not_json(&self) -> bool {
        serde_json::from_slice::<Value>(&self.text).is_err()
    }
}

const HOLE: &str = "\u{1}junk";

fn mutate(rng: &mut Rng, file: &Value) -> Mutant {
    let mut all = Vec::new();
    paths(file, &mut Vec::new(), &mut all);
    let text = |v: &Value| v.to_string().into_bytes();
    let mut v = file.clone();
    let kind = rng.next_u64() % 9;
    match kind {
        0..=2 => {
            let path = pick(rng, &all).clone();
            let (token, junk) = junk(rng);
            let (parent, last) = parent_mut(&mut v, &path).unwrap();
            let slot = match last {
                Step::Key(k) => parent.as_object_mut().unwrap().get_mut(&k).unwrap(),
                Step::Index(i) => &mut parent.as_array_mut().unwrap()[i],
            };
            *slot = junk.clone().unwrap_or_else(|| json!(HOLE));
            let written = v.to_string().replacen(&json!(HOLE).to_string(), &token, 1);
            Mutant {
                text: written.into_bytes(),
                value: Some(v),
                kind: "a value replaced",
            }
        }
        3 => {
            let path = pick(rng, &all).clone();
            let (parent, last) = parent_mut(&mut v, &path).unwrap();
            match last {
                Step::Key(k) => {
                    parent.as_object_mut().unwrap().remove(&k);
                }
                Step::Index(i) => {
                    parent.as_array_mut().unwrap().remove(i);
                }
            }
            Mutant {
                text: text(&v),
                value: Some(v),
                kind: "a field or element removed",
            }
        }
        4 => {
            // an element repeated (a moment arm twice, a segment more)
            let arrays: Vec<_> = all
                .iter()
                .filter(|p| matches!(p.last(), Some(Step::Index(_))))
                .cloned()
                .collect();
            if let Some(path) = arrays.get((rng.next_u64() % arrays.len().max(1) as u64) as usize) {
                let (parent, last) = parent_mut(&mut v, path).unwrap();
                if let Step::Index(i) = last {
                    let a = parent.as_array_mut().unwrap();
                    let x = a[i].clone();
                    a.insert(i, x);
                }
            }
            Mutant {
                text: text(&v),
                value: Some(v),
                kind: "an element repeated",
            }
        }
        5 => {
            // an unknown field in some object
            let mut objects: Vec<Vec<Step>> = all
                .iter()
                .filter(|p| get(file, p).is_some_and(Value::is_object))
                .cloned()
                .collect();
            objects.push(Vec::new());
            let path = pick(rng, &objects).clone();
            let key = if coin(rng) {
                "tendon".to_string()
            } else {
                "k".repeat(5000)
            };
            let mut target = &mut v;
            for s in &path {
                target = match s {
                    Step::Key(k) => target.as_object_mut().unwrap().get_mut(k).unwrap(),
                    Step::Index(i) => &mut target.as_array_mut().unwrap()[*i],
                };
            }
            target.as_object_mut().unwrap().insert(key, json!(1.0));
            Mutant {
                text: text(&v),
                value: Some(v),
                kind: "an unknown field",
            }
        }
        6 => {
            let mut t = text(&v);
            let cut = (rng.next_u64() % t.len() as u64) as usize;
            t.truncate(cut);
            Mutant {
                value: reference(&t, file),
                text: t,
                kind: "the text cut",
            }
        }
        7 => {
            let mut t = text(&v);
            let at = (rng.next_u64() % (t.len() as u64 + 1)) as usize;
            let byte = *pick(
                rng,
                &[
                    0xff, 0xc3, 0x80, b'{', b']', b',', b'"', b'\\', 0, b'E', b'.', b'-', b'0',
                    b'9',
                ],
            );
            t.insert(at, byte);
            Mutant {
                value: reference(&t, file),
                text: t,
                kind: "a byte inserted",
            }
        }
        _ => {
            let t = if coin(rng) {
                format!("[{v}]").into_bytes()
            } else {
                // a byte-order mark: still valid
                let mut t = b"\xEF\xBB\xBF".to_vec();
                t.extend(text(&v));
                t
            };
            Mutant {
                value: serde_json::from_slice(t.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&t)).ok(),
                text: t,
                kind: "wrapped in a list or a byte-order mark first",
            }
        }
    }
}

/// The value of a mutated text, to resolve error paths in: none if it is not
/// JSON, the file's if serde_json finds a number beyond f64 (a byte inserted
/// into a number, `1.5E9999`: the library names that number's field, or
/// gives the line and column of a number that is not JSON, `1.5E99e-6`).
fn reference(text: &[u8], file: &Value) -> Option<Value> {
    match serde_json::from_slice(text) {
        Ok(v) => Some(v),
        Err(e) if e.to_string().starts_with("number out of range") => Some(file.clone()),
        Err(_) => None,
    }
}

/// Parses the path an error message starts with: `a.b[2].c`, then `: ` or
/// ` (muscle …): `.
fn leading_path(s: &str) -> Option<Vec<Step>> {
    let end = s.find(": ")?;
    let head = &s[..end];
    let head = match head.find(" (muscle ") {
        Some(i) => &head[..i],
        None => head,
    };
    if head.is_empty() || head.contains(' ') {
        return None;
    }
    let mut steps = Vec::new();
    for part in head.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return None;
        }
        steps.push(Step::Key(key.into()));
        while let Some(r) = rest.strip_prefix('[') {
            let close = r.find(']')?;
            steps.push(Step::Index(r[..close].parse().ok()?));
            rest = &r[close + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    Some(steps)
}

/// The required fields of the top level (an error about one missing has no
/// path but names it).
const REQUIRED: [&str; 2] = ["segments", "joint_range"];

/// An error of a file: short, and it names its place in the file.
fn check_error(message: &str, mutant: &Mutant) -> Result<(), TestCaseError> {
    check(message.chars().count() <= LONGEST, || {
        format!("{} characters: {message}", message.chars().count())
    })?;
    let rest = message
        .strip_prefix("model file: ")
        .ok_or_else(|| TestCaseError::fail(format!("not a model file error: {message}")))?;
    if let Some(path) = leading_path(rest) {
        let value = mutant.value.as_ref().ok_or_else(|| {
            TestCaseError::fail(format!("a path in a file that is not JSON: {message}"))
        })?;
        return check(get(value, &path).is_some(), || {
            format!("the path of `{message}` is not in the file {value}")
        });
    }
    // errors of the whole file
    let whole = match &mutant.value {
        Some(Value::Object(m)) => {
            REQUIRED.iter().any(|f| {
                m.get(*f).is_none_or(Value::is_null) && rest == format!("missing field `{f}`")
            }) || rest.starts_with("unknown field `")
        }
        Some(_) => rest.starts_with("the file must be a JSON object"),
        None => rest.starts_with("is not UTF-8 text: byte 0x"),
    };
    // a text that is not JSON (its value, if any, that of the file it was
    // made from, for a number beyond f64): its line and column
    let whole =
        whole || (mutant.not_json() && rest.contains(" at line ") && rest.contains(" column "));
    check(whole, || format!("`{message}` names no field of the file"))
}

/// A point of the model (angles inside their ranges, activations and
/// controls in (0, 1)).
fn point(model: &Model, file: &ModelFile, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let (n, m, k) = (model.state_dim(), model.control_dim(), model.joints());
    let mut x = vec![0.0; n];
    for (j, r) in file.joint_range.iter().enumerate() {
        x[j] = rng.uniform(r[0], r[1]);
        x[k + j] = rng.uniform(-1.0, 1.0);
    }
    for a in &mut x[2 * k..] {
        *a = rng.uniform(0.05, 0.95);
    }
    (x, (0..m).map(|_| rng.uniform(0.0, 1.0)).collect())
}

#[test]
fn fuzz_model_files() {
    let strategy = (any::<u64>(), 1usize..=3, 0usize..=8);
    runner()
        .run(&strategy, |(seed, k, p)| {
            let mut rng = Rng(seed);
            let file = random_model(&mut rng, k, p);
            let text = file.to_string();
            let parsed = ModelFile::from_json(&text)
                .map_err(|e| TestCaseError::fail(format!("{e}\nin the valid file {text}")))?;
            let model = parsed
                .build()
                .map_err(|e| TestCaseError::fail(format!("{e}\nin the valid file {text}")))?;
            let (n, m) = model.dims();
            let controls = if p == 0 { k } else { p };
            check((n, m) == (2 * k + p, controls), || {
                format!("dimensions {:?} of {k} segments, {p} muscles", (n, m))
            })?;
            let (x, u) = point(&model, &parsed, &mut rng);
            let mut xdot = vec![0.0; n];
            let (mut fx, mut fu) = (vec![0.0; n * n], vec![0.0; n * m]);
            // a muscle stretched beyond its curves is a domain error, not a panic
            if model.derivative(&x, &u, &mut xdot).is_ok() {
                check(xdot.iter().all(|v| v.is_finite()), || {
                    format!("ẋ = {xdot:?} at {x:?} of {text}")
                })?;
                model
                    .jacobians(&x, &u, &mut fx, &mut fu)
                    .map_err(|e| TestCaseError::fail(format!("jacobians: {e}")))?;
            }
            // pretty-printed, the same model
            let pretty = serde_json::to_string_pretty(&file).unwrap();
            check(ModelFile::from_json(&pretty).ok() == Some(parsed), || {
                "the pretty-printed file reads differently".into()
            })?;
            count("valid", "built");
            for _ in 0..4 {
                let mutant = mutate(&mut rng, &file);
                match ModelFile::from_slice(&mutant.text).and_then(|f| f.build()) {
                    Ok(model) => {
                        let mut xdot = vec![0.0; model.state_dim()];
                        let (x, u) = point(
                            &model,
                            &ModelFile::from_slice(&mutant.text).unwrap(),
                            &mut rng,
                        );
                        let _ = model.derivative(&x, &u, &mut xdot);
                        count(mutant.kind, "still valid");
                    }
                    Err(e) => {
                        check_error(&e.to_string(), &mutant).map_err(|f| {
                            TestCaseError::fail(format!(
                                "{f}\n({}; the file: {})",
                                mutant.kind,
                                String::from_utf8_lossy(
                                    &mutant.text[..mutant.text.len().min(3000)]
                                )
                            ))
                        })?;
                        count(mutant.kind, "an error naming its place");
                    }
                }
            }
            Ok(())
        })
        .unwrap();
    let counts = COUNTS.lock().unwrap();
    println!(
        "fuzz_model_files: {} files, 0 failures",
        counts.values().sum::<usize>()
    );
    for (k, v) in counts.iter() {
        println!("  {k}: {v}");
    }
}
