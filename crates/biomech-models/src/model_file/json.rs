//! Reading a model file's text into a [`ModelFile`]: every error names the
//! field where it is, as a path into the file (`muscles[1].moment_arms[0].joint`),
//! quotes at most [`QUOTE_CHARS`](crate::error::QUOTE_CHARS) characters of
//! any value, and prints numbers short (`1e308`).
//!
//! The text is parsed into a [`serde_json::Value`] first (a syntax error
//! gives its line and column), then read field by field. JSON has no NaN or
//! infinity, but Python's `json` writes them (`NaN`, `Infinity`,
//! `-Infinity`) and a number like `1e999` overflows; such a token is read as
//! a marked string, so that the error names its field instead of a column
//! of text the user may never have seen.

use std::borrow::Cow;

use serde_json::{Map, Value};

use super::{at, CurvesName, ModelFile, MomentArmFile, MuscleFile, SegmentFile, TensionFile, FILE};
use crate::error::{cut, num, quoted, BiomechError};

/// The prefix of the string a non-finite number token is read as (a NUL
/// first: no model file has it in a number's place).
const NON_FINITE: &str = "\u{0}non-finite ";

/// The text of a file as UTF-8 (a leading byte-order mark skipped); an error
/// gives the line and column of the first byte that is not UTF-8.
pub(crate) fn decode(bytes: &[u8]) -> Result<&str, BiomechError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    std::str::from_utf8(bytes).map_err(|e| {
        let good = &bytes[..e.valid_up_to()];
        let line = 1 + good.iter().filter(|b| **b == b'\n').count();
        let line_start = good.iter().rposition(|b| *b == b'\n').map_or(0, |p| p + 1);
        // the column in characters, as an editor shows it
        let column = 1 + String::from_utf8_lossy(&good[line_start..]).chars().count();
        BiomechError::InvalidParameter {
            what: FILE,
            reason: format!(
                "is not UTF-8 text: byte 0x{:02x} at line {line} column {column} is not valid \
                 UTF-8 (save the file as UTF-8)",
                bytes[e.valid_up_to()]
            ),
        }
    })
}

/// `text` with every non-finite number token outside strings replaced by a
/// [`NON_FINITE`] string, and for each replacement the offset in the new
/// text where it ends and how much longer the new text is up to there.
fn mark_non_finite(text: &str) -> (Cow<'_, str>, Vec<(usize, isize)>) {
    let b = text.as_bytes();
    let (mut out, mut shifts) = (String::new(), Vec::new());
    let (mut i, mut last, mut in_string, mut grown) = (0, 0, false, 0isize);
    while i < b.len() {
        let c = b[i];
        if in_string {
            match c {
                b'\\' => i += 2,
                b'"' => {
                    in_string = false;
                    i += 1;
                }
                _ => i += 1,
            }
            continue;
        }
        let len = if c == b'"' {
            in_string = true;
            i += 1;
            continue;
        } else if b[i..].starts_with(b"NaN") {
            3
        } else if b[i..].starts_with(b"Infinity") {
            8
        } else if b[i..].starts_with(b"-Infinity") {
            9
        } else if c == b'-' || c.is_ascii_digit() {
            let n = b[i..]
                .iter()
                .take_while(|c| c.is_ascii_digit() || matches!(c, b'-' | b'+' | b'.' | b'e' | b'E'))
                .count();
            // the token is ASCII, so `i..i + n` are character boundaries;
            // one that is not a JSON number is left to the parser's error
            let token = &text[i..i + n];
            match token.parse::<f64>() {
                Ok(v) if v.is_infinite() && is_json_number(token.as_bytes()) => n,
                _ => {
                    i += n;
                    continue;
                }
            }
        } else {
            i += 1;
            continue;
        };
        out.push_str(&text[last..i]);
        let marked = format!("\"\\u0000non-finite {}\"", cut(&text[i..i + len]));
        out.push_str(&marked);
        grown += marked.len() as isize - len as isize;
        shifts.push((out.len(), grown));
        i += len;
        last = i;
    }
    if shifts.is_empty() {
        return (Cow::Borrowed(text), shifts);
    }
    out.push_str(&text[last..]);
    (Cow::Owned(out), shifts)
}

/// `-?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?`, JSON's number.
fn is_json_number(b: &[u8]) -> bool {
    let digits = |b: &[u8]| b.iter().take_while(|c| c.is_ascii_digit()).count();
    let mut i = usize::from(b.first() == Some(&b'-'));
    match digits(&b[i..]) {
        0 => return false,
        n if n > 1 && b[i] == b'0' => return false,
        n => i += n,
    }
    if b.get(i) == Some(&b'.') {
        match digits(&b[i + 1..]) {
            0 => return false,
            n => i += 1 + n,
        }
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        match digits(&b[i..]) {
            0 => return false,
            n => i += n,
        }
    }
    i == b.len()
}

/// A syntax error of the marked text, its column moved back to the text as
/// written.
fn syntax_error(e: &serde_json::Error, marked: &str, shifts: &[(usize, isize)]) -> BiomechError {
    let (line, column) = (e.line(), e.column());
    let message = e.to_string();
    let message = message
        .strip_suffix(&format!(" at line {line} column {column}"))
        .unwrap_or(&message);
    let grown_at = |offset: usize| {
        shifts
            .iter()
            .take_while(|s| s.0 <= offset)
            .last()
            .map_or(0, |s| s.1)
    };
    let line_start = marked
        .bytes()
        .enumerate()
        .filter(|(_, b)| *b == b'\n')
        .nth(line.saturating_sub(2))
        .map_or(0, |(p, _)| if line > 1 { p + 1 } else { 0 });
    let offset = line_start + column.saturating_sub(1);
    let column = (column as isize - (grown_at(offset) - grown_at(line_start))).max(1);
    BiomechError::InvalidParameter {
        what: FILE,
        reason: format!("{message} at line {line} column {column}"),
    }
}

/// Parses a model file's text (see [`ModelFile::from_json`]).
pub(crate) fn parse(text: &str) -> Result<ModelFile, BiomechError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let (marked, shifts) = mark_non_finite(text);
    let value: Value =
        serde_json::from_str(&marked).map_err(|e| syntax_error(&e, &marked, &shifts))?;
    read_model(&value)
}

/// What a value is, short: `the string "abc…"`, `1e308`, `an array of 3
/// values`.
fn describe(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n
            .as_f64()
            .map_or_else(|| cut(&n.to_string()).into_owned(), num),
        Value::String(s) => match s.strip_prefix(NON_FINITE) {
            Some(token) => token.into(),
            None => format!("the string {}", quoted(s)),
        },
        Value::Array(a) => format!("an array of {} values", a.len()),
        Value::Object(_) => "an object".into(),
    }
}

/// A place in the file: its path and, inside a muscle, the muscle's name.
#[derive(Clone)]
struct Place {
    path: String,
    muscle: Option<String>,
}

impl Place {
    fn key(&self, key: &str) -> Place {
        Place {
            path: if self.path.is_empty() {
                key.into()
            } else {
                format!("{}.{key}", self.path)
            },
            muscle: self.muscle.clone(),
        }
    }
    fn index(&self, i: usize) -> Place {
        Place {
            path: format!("{}[{i}]", self.path),
            muscle: self.muscle.clone(),
        }
    }
    fn err(&self, reason: impl std::fmt::Display) -> BiomechError {
        at(&self.path, self.muscle.as_deref(), reason)
    }

    fn number(&self, v: &Value) -> Result<f64, BiomechError> {
        match v {
            Value::Number(n) => n.as_f64().ok_or_else(|| self.err("is not a number")),
            Value::String(s) if s.starts_with(NON_FINITE) => Err(self.err(format!(
                "must be a finite number, got {} (JSON has no NaN or infinity)",
                describe(v)
            ))),
            _ => Err(self.err(format!("expected a number, got {}", describe(v)))),
        }
    }
    fn numbers(&self, v: &Value) -> Result<Vec<f64>, BiomechError> {
        self.array(v, "numbers")?
            .iter()
            .enumerate()
            .map(|(i, x)| self.index(i).number(x))
            .collect()
    }
    fn array<'a>(&self, v: &'a Value, of: &str) -> Result<&'a [Value], BiomechError> {
        match v {
            Value::Array(a) => Ok(a),
            _ => Err(self.err(format!("expected an array of {of}, got {}", describe(v)))),
        }
    }
    fn string(&self, v: &Value) -> Result<String, BiomechError> {
        match v {
            Value::String(s) if !s.starts_with(NON_FINITE) => Ok(s.clone()),
            _ => Err(self.err(format!("expected a string, got {}", describe(v)))),
        }
    }
    /// A joint index: a whole number ≥ 0 (`1.0` too, as Python may write it).
    fn joint(&self, v: &Value) -> Result<usize, BiomechError> {
        let whole = match v {
            Value::Number(n) => n.as_u64().or_else(|| {
                n.as_f64()
                    .filter(|x| x.fract() == 0.0 && (0.0..1e15).contains(x))
                    .map(|x| x as u64)
            }),
            _ => None,
        };
        whole.and_then(|j| usize::try_from(j).ok()).ok_or_else(|| {
            self.err(format!(
                "expected a joint index (0, 1, …), got {}",
                describe(v)
            ))
        })
    }
}

/// The fields of one JSON object of the file.
struct Object<'a> {
    place: Place,
    map: &'a Map<String, Value>,
}

impl<'a> Object<'a> {
    /// `v` as an object with no fields but `fields`.
    fn new(place: Place, v: &'a Value, fields: &[&str]) -> Result<Self, BiomechError> {
        let list = || {
            fields
                .iter()
                .map(|f| format!("`{f}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let Value::Object(map) = v else {
            let what = if place.path.is_empty() {
                "the file must be a JSON object"
            } else {
                "expected an object"
            };
            return Err(place.err(format!(
                "{what} with the fields {}, got {}",
                list(),
                describe(v)
            )));
        };
        if let Some(key) = map.keys().find(|k| !fields.contains(&k.as_str())) {
            return Err(place.err(format!(
                "unknown field `{}`, expected one of {}",
                cut(key).escape_debug(),
                list()
            )));
        }
        Ok(Self { place, map })
    }

    /// A field's value; `null` is the same as no field.
    fn get(&self, key: &str) -> Option<(Place, &'a Value)> {
        self.map
            .get(key)
            .filter(|v| !v.is_null())
            .map(|v| (self.place.key(key), v))
    }
    fn required(&self, key: &str) -> Result<(Place, &'a Value), BiomechError> {
        self.get(key)
            .ok_or_else(|| self.place.err(format!("missing field `{key}`")))
    }
    fn number(&self, key: &str) -> Result<Option<f64>, BiomechError> {
        self.get(key).map(|(p, v)| p.number(v)).transpose()
    }
    fn required_number(&self, key: &str) -> Result<f64, BiomechError> {
        let (p, v) = self.required(key)?;
        p.number(v)
    }
}

const MODEL_FIELDS: [&str; 11] = [
    "name",
    "segments",
    "viscosity",
    "joint_range",
    "muscles",
    "specific_tension",
    "curves",
    "tension",
    "max_velocity",
    "t_act",
    "t_deact",
];
const SEGMENT_FIELDS: [&str; 4] = ["mass", "length", "com", "inertia"];
const MUSCLE_FIELDS: [&str; 9] = [
    "name",
    "moment_arms",
    "max_force",
    "pcsa",
    "length_at_min",
    "length_at_max",
    "optimal_fiber_length",
    "tendon_slack_length",
    "length_at_zero",
];
const ARM_FIELDS: [&str; 5] = ["joint", "a", "b", "c", "polynomial"];
const TENSION_FIELDS: [&str; 16] = [
    "af",
    "nf0",
    "nf1",
    "fl_beta",
    "fl_omega",
    "fl_rho",
    "vmax",
    "cv0",
    "cv1",
    "bv",
    "av0",
    "av1",
    "av2",
    "fp_scale",
    "fp_offset",
    "fp_slope",
];

fn read_model(v: &Value) -> Result<ModelFile, BiomechError> {
    let top = Place {
        path: String::new(),
        muscle: None,
    };
    let o = Object::new(top, v, &MODEL_FIELDS)?;
    let name = o.get("name").map(|(p, v)| p.string(v)).transpose()?;
    let (p, v) = o.required("segments")?;
    let segments = p
        .array(v, "segments")?
        .iter()
        .enumerate()
        .map(|(i, s)| read_segment(p.index(i), s))
        .collect::<Result<_, _>>()?;
    let viscosity = o
        .get("viscosity")
        .map(|(p, v)| {
            p.array(v, "rows")?
                .iter()
                .enumerate()
                .map(|(i, row)| p.index(i).numbers(row))
                .collect::<Result<Vec<_>, _>>()
        })
        .transpose()?;
    let (p, v) = o.required("joint_range")?;
    let joint_range = p
        .array(v, "[lower, upper] pairs")?
        .iter()
        .enumerate()
        .map(|(i, pair)| {
            let p = p.index(i);
            match p.numbers(pair)?.as_slice() {
                &[lo, hi] => Ok([lo, hi]),
                other => Err(p.err(format!(
                    "expected [lower, upper], got an array of {} values",
                    other.len()
                ))),
            }
        })
        .collect::<Result<_, _>>()?;
    let muscles = match o.get("muscles") {
        None => Vec::new(),
        Some((p, v)) => p
            .array(v, "muscles")?
            .iter()
            .enumerate()
            .map(|(i, m)| read_muscle(p.index(i), m))
            .collect::<Result<_, _>>()?,
    };
    let curves = o
        .get("curves")
        .map(|(p, v)| match v.as_str() {
            Some("paper") => Ok(CurvesName::Paper),
            Some("degroote") => Ok(CurvesName::Degroote),
            _ => Err(p.err(format!(
                "expected \"paper\" or \"degroote\", got {}",
                describe(v)
            ))),
        })
        .transpose()?;
    let tension = o
        .get("tension")
        .map(|(p, v)| read_tension(p, v))
        .transpose()?;
    Ok(ModelFile {
        name,
        segments,
        viscosity,
        joint_range,
        muscles,
        specific_tension: o.number("specific_tension")?,
        curves,
        tension,
        max_velocity: o.number("max_velocity")?,
        t_act: o.number("t_act")?,
        t_deact: o.number("t_deact")?,
    })
}

fn read_segment(place: Place, v: &Value) -> Result<SegmentFile, BiomechError> {
    let o = Object::new(place, v, &SEGMENT_FIELDS)?;
    Ok(SegmentFile {
        mass: o.required_number("mass")?,
        length: o.required_number("length")?,
        com: o.required_number("com")?,
        inertia: o.required_number("inertia")?,
    })
}

fn read_muscle(mut place: Place, v: &Value) -> Result<MuscleFile, BiomechError> {
    // errors inside the muscle name it, once its name is known
    if let Some(Value::String(name)) = v.get("name") {
        if !name.starts_with(NON_FINITE) {
            place.muscle = Some(name.clone());
        }
    }
    let o = Object::new(place, v, &MUSCLE_FIELDS)?;
    let (p, name) = o.required("name")?;
    let name = p.string(name)?;
    let (p, arms) = o.required("moment_arms")?;
    let moment_arms = p
        .array(arms, "moment arms")?
        .iter()
        .enumerate()
        .map(|(i, r)| read_arm(p.index(i), r))
        .collect::<Result<_, _>>()?;
    Ok(MuscleFile {
        name,
        moment_arms,
        max_force: o.number("max_force")?,
        pcsa: o.number("pcsa")?,
        length_at_min: o.number("length_at_min")?,
        length_at_max: o.number("length_at_max")?,
        optimal_fiber_length: o.number("optimal_fiber_length")?,
        tendon_slack_length: o.number("tendon_slack_length")?,
        length_at_zero: o.number("length_at_zero")?,
    })
}

fn read_arm(place: Place, v: &Value) -> Result<MomentArmFile, BiomechError> {
    let o = Object::new(place, v, &ARM_FIELDS)?;
    let (p, joint) = o.required("joint")?;
    Ok(MomentArmFile {
        joint: p.joint(joint)?,
        a: o.number("a")?,
        b: o.number("b")?,
        c: o.number("c")?,
        polynomial: o.get("polynomial").map(|(p, v)| p.numbers(v)).transpose()?,
    })
}

fn read_tension(place: Place, v: &Value) -> Result<TensionFile, BiomechError> {
    let o = Object::new(place, v, &TENSION_FIELDS)?;
    Ok(TensionFile {
        af: o.number("af")?,
        nf0: o.number("nf0")?,
        nf1: o.number("nf1")?,
        fl_beta: o.number("fl_beta")?,
        fl_omega: o.number("fl_omega")?,
        fl_rho: o.number("fl_rho")?,
        vmax: o.number("vmax")?,
        cv0: o.number("cv0")?,
        cv1: o.number("cv1")?,
        bv: o.number("bv")?,
        av0: o.number("av0")?,
        av1: o.number("av1")?,
        av2: o.number("av2")?,
        fp_scale: o.number("fp_scale")?,
        fp_offset: o.number("fp_offset")?,
        fp_slope: o.number("fp_slope")?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_tokens_are_marked_outside_strings_only() {
        let text = r#"{"a": NaN, "b": [-Infinity, 1e999, 2], "c": "NaN 1e999", "d": 1e5}"#;
        let (marked, shifts) = mark_non_finite(text);
        let v: Value = serde_json::from_str(&marked).unwrap();
        assert_eq!(v["a"], format!("{NON_FINITE}NaN"));
        assert_eq!(v["b"][0], format!("{NON_FINITE}-Infinity"));
        assert_eq!(v["b"][1], format!("{NON_FINITE}1e999"));
        assert_eq!(v["b"][2], 2);
        assert_eq!(v["c"], "NaN 1e999");
        assert_eq!(v["d"], 1e5);
        assert_eq!(shifts.len(), 3);
        assert!(matches!(mark_non_finite("[1, 2]").0, Cow::Borrowed(_)));
        // not JSON numbers, though Rust reads them: left to the parser
        for bad in ["3.E999", "01e999", "1e+", "1.e999", "1e999.5"] {
            assert!(matches!(mark_non_finite(bad).0, Cow::Borrowed(_)), "{bad}");
        }
        for good in ["1e999", "-1E+999", "0.5e999", "123.456e400"] {
            assert!(matches!(mark_non_finite(good).0, Cow::Owned(_)), "{good}");
        }
        let e = parse(r#"{"segments": [{"mass": 3.E999}]}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at line 1 column"), "{e}");
    }

    #[test]
    fn syntax_errors_give_the_column_of_the_text_as_written() {
        // the `x` is at column 15 as written, and further right once NaN is marked
        let e = parse(r#"{"a": [NaN, 1 x]}"#).unwrap_err().to_string();
        assert!(e.ends_with("at line 1 column 15"), "{e}");
        let plain = serde_json::from_str::<Value>(r#"{"a": [0.0, 1 x]}"#).unwrap_err();
        assert_eq!(plain.column(), 15);
        let e = parse("{\"a\": NaN,\n \"b\": [Infinity, 1 x]}")
            .unwrap_err()
            .to_string();
        assert!(e.ends_with("at line 2 column 20"), "{e}");
    }

    #[test]
    fn decode_skips_a_byte_order_mark_and_locates_bad_bytes() {
        assert_eq!(decode(b"\xEF\xBB\xBF{}").unwrap(), "{}");
        let e = decode(b"{\n \"\xc3\xa9\": \xff}").unwrap_err().to_string();
        assert!(e.contains("byte 0xff at line 2 column 7"), "{e}");
    }
}
