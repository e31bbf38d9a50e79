//! The lists of methods a reader sees agree with `Method::ALL`, the one
//! list the code loops over: the method table of docs/architecture.md
//! (names and files), and README's list of `Method` variants. (The Python
//! docstring's list is checked against `ilqr.METHODS` by the Python tests.)

use ilqr::core::Method;
use std::collections::BTreeSet;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn the_architecture_docs_table_lists_every_method_and_its_file() {
    let doc = read("docs/architecture.md");
    let mut names = BTreeSet::new();
    for line in doc.lines().map(str::trim) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // | `Method::Ilqr` | `ilqr` | `methods/ilqr.rs` |
        if cells.len() >= 4 && cells[1].starts_with("`Method::") {
            let variant = cells[1].trim_matches('`').trim_start_matches("Method::");
            let name = cells[2].trim_matches('`');
            let file = cells[3].trim_matches('`');
            let method: Method = name.parse().unwrap_or_else(|e| panic!("{line}: {e}"));
            assert_eq!(format!("{method:?}"), variant, "{line}");
            assert_eq!(method.name(), name, "{line}");
            let path = root().join("crates/ilqr-core/src").join(file);
            assert!(path.is_file(), "{line}: no file {}", path.display());
            assert!(names.insert(name.to_string()), "{line}: listed twice");
        }
    }
    let all: BTreeSet<String> = Method::ALL.iter().map(|m| m.name().to_string()).collect();
    assert_eq!(
        names, all,
        "docs/architecture.md's method table against Method::ALL"
    );
}

#[test]
fn the_readme_lists_every_method_variant() {
    let readme = read("README.md");
    let start = readme
        .find("Methods: `Options { method, .. }`")
        .expect("README's sentence on the methods");
    let end = readme[start..]
        .find("every method obeys")
        .expect("the sentence's end");
    let sentence = &readme[start..start + end];
    for method in Method::ALL {
        let variant = format!("`{method:?}`");
        assert!(
            sentence.contains(&variant),
            "README's list of methods lacks {variant}: {sentence}"
        );
    }
    // and no variant it names is unknown
    let named = sentence.split('`').skip(1).step_by(2);
    let known: BTreeSet<String> = Method::ALL.iter().map(|m| format!("{m:?}")).collect();
    for word in named.filter(|w| w.chars().all(char::is_alphanumeric)) {
        if word.chars().next().is_some_and(char::is_uppercase) && word != "Options" {
            assert!(
                known.contains(word),
                "README names a method {word:?} the core lacks"
            );
        }
    }
}
