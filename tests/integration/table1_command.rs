//! The Table 1 command runs (one repeat) and prints every row.

use std::process::Command;

/// The method column of a row of `problem`, if `line` is one.
fn method_of<'a>(line: &'a str, problem: &str) -> Option<&'a str> {
    line.strip_prefix(problem)?.split_whitespace().next()
}

#[test]
fn table1_prints_every_problem_and_method() {
    let out = Command::new(env!("CARGO_BIN_EXE_table1"))
        .args(["--repeats", "1"])
        .output()
        .expect("table1 runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for problem in ["torque arm", "muscle arm", "pendulum"] {
        for method in ilqr::core::Method::DETERMINISTIC.map(|m| m.name()) {
            let row = text
                .lines()
                .find(|l| method_of(l, problem) == Some(method))
                .unwrap_or_else(|| panic!("no row for {problem} / {method}:\n{text}"));
            assert!(row.contains('e'), "row without a cost: {row}");
        }
    }
    // ILQR converges on all three problems
    let ilqr_rows: Vec<_> = text
        .lines()
        .filter(|l| {
            ["torque arm", "muscle arm", "pendulum"]
                .iter()
                .any(|p| method_of(l, p) == Some("ilqr"))
        })
        .collect();
    assert_eq!(ilqr_rows.len(), 3);
    assert!(
        ilqr_rows.iter().all(|l| l.contains("converged_")),
        "{ilqr_rows:?}"
    );
    let bad = Command::new(env!("CARGO_BIN_EXE_table1"))
        .args(["--repeats", "zero"])
        .output()
        .expect("table1 runs");
    assert!(!bad.status.success());
    // the columns line up whatever the time units: in every row the
    // status starts where the header's "status" does, and every row is as
    // wide as the header
    let chars_before = |l: &str, pat: &str| l.find(pat).map(|b| l[..b].chars().count());
    let header = text.lines().find(|l| l.starts_with("problem")).unwrap();
    for line in text.lines().filter(|l| {
        ["torque arm", "muscle arm", "pendulum"]
            .iter()
            .any(|p| method_of(l, p).is_some())
    }) {
        let status = status_word(line);
        assert_eq!(
            chars_before(line, &format!("  {status} ")).map(|c| c + 2),
            chars_before(header, "status"),
            "{line}"
        );
        assert_eq!(line.chars().count(), header.chars().count(), "{line}");
    }
}

/// The status name in a row.
fn status_word(line: &str) -> &str {
    line.split_whitespace()
        .find(|w| ilqr::core::Status::ALL.iter().any(|s| s.name() == *w))
        .unwrap_or("")
}

/// `--convergence R` prints a row per method for each problem, with the
/// best-minimum count over the R + 1 starts; `--set` changes an option
/// (and names a wrong one).
#[test]
fn convergence_mode_prints_every_method_and_takes_options() {
    let out = Command::new(env!("CARGO_BIN_EXE_table1"))
        .args(["--convergence", "1", "--set", "max_iter=300"])
        .output()
        .expect("table1 runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("max_iter = 300"), "{text}");
    for method in ilqr::core::Method::DETERMINISTIC.map(|m| m.name()) {
        let rows: Vec<_> = text
            .lines()
            .filter(|l| l.split_whitespace().next() == Some(method))
            .collect();
        assert_eq!(rows.len(), 3, "{method}:\n{text}");
        // the last column counts the starts in the best minimum, of 2
        assert!(
            rows.iter().all(|r| r.trim_end().ends_with("/2")),
            "{rows:?}"
        );
    }
    // ILQR reaches the torque arm's and the pendulum's optimum from both
    let ilqr: Vec<_> = text.lines().filter(|l| l.starts_with("ilqr ")).collect();
    assert!(
        ilqr[1..].iter().all(|r| r.trim_end().ends_with("2/2")),
        "{ilqr:?}"
    );
    let bad = Command::new(env!("CARGO_BIN_EXE_table1"))
        .args(["--convergence", "1", "--set", "speed=3"])
        .output()
        .expect("table1 runs");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("speed"));
}
