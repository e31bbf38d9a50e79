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
        for method in ["ode", "cgd", "ddp", "ilqr", "ilqr-paper"] {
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
        ilqr_rows.iter().all(|l| l.contains("conv(")),
        "{ilqr_rows:?}"
    );
    let bad = Command::new(env!("CARGO_BIN_EXE_table1"))
        .args(["--repeats", "zero"])
        .output()
        .expect("table1 runs");
    assert!(!bad.status.success());
}
