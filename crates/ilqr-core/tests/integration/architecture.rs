//! The shape of the crate: which of its files import which.
//!
//! A file `a` depends on a file `b` when `a` names (in a `use` or in a path
//! `crate::…`, `super::…`, `self::…`) an item that `b` defines; a path
//! through a re-export (`pub use` in a `mod.rs` or in `lib.rs`) counts for
//! the file that defines the item, and the re-export itself counts for the
//! file that makes it. Comments and doc comments (intra-doc links) do not
//! count. The test fails if files import each other in a circle of more
//! than two, printing the circle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A source file and its module path (`[]` for `lib.rs`).
struct File {
    path: String,
    module: Vec<String>,
    /// The text without comments and string literals.
    code: String,
}

fn collect(dir: &Path, root: &Path, out: &mut Vec<File>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect(&p, root, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            let rel = p
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            let mut module: Vec<String> = rel
                .trim_end_matches(".rs")
                .split('/')
                .map(String::from)
                .collect();
            if matches!(module.last().map(String::as_str), Some("mod" | "lib")) {
                module.pop();
            }
            let text = std::fs::read_to_string(&p).unwrap();
            out.push(File {
                path: rel,
                module,
                code: strip(&text),
            });
        }
    }
}

/// The text with comments, string and char literals blanked out.
fn strip(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c == '"' {
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if c == '\'' && b.get(i + 2) == Some(&'\'') {
            // a char literal 'x' (lifetimes have no closing quote)
            i += 3;
            out.push_str("' '");
        } else if c == '\'' && next == Some('\\') {
            i += 2;
            while i < b.len() && b[i] != '\'' {
                i += 1;
            }
            i += 1;
            out.push_str("' '");
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// The inline modules of `code` (`mod tests { … }`): byte ranges of their
/// bodies with their names.
fn inline_modules(code: &str) -> Vec<(usize, usize, String)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut pos = 0;
    while let Some(off) = code[pos..].find("mod ") {
        let at = pos + off;
        pos = at + 4;
        if at > 0 && is_ident(b[at - 1] as char) {
            continue;
        }
        let rest = &code[at + 4..];
        let name: String = rest.chars().take_while(|c| is_ident(*c)).collect();
        let after = rest[name.len()..].trim_start();
        if name.is_empty() || !after.starts_with('{') {
            continue;
        }
        let open = at + 4 + name.len() + (rest[name.len()..].len() - after.len());
        let mut depth = 0;
        let mut end = code.len();
        for (i, c) in code[open..].char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = open + i;
                        break;
                    }
                }
                _ => {}
            }
        }
        out.push((open, end, name));
    }
    out
}

/// The module path of the code at byte `at` of a file of `module`.
fn module_at(module: &[String], inline: &[(usize, usize, String)], at: usize) -> Vec<String> {
    let mut m = module.to_vec();
    for (start, end, name) in inline {
        if *start < at && at < *end {
            m.push(name.clone());
        }
    }
    m
}

/// The paths of the `use` declarations of `code` (use trees expanded), each
/// with whether it is a re-export and where it stands, and the code outside
/// them (blanked, so that positions keep).
fn use_paths(code: &str) -> (Vec<(Vec<String>, bool, usize)>, String) {
    let mut paths = Vec::new();
    let mut rest = String::new();
    let mut pos = 0;
    let bytes = code.as_bytes();
    while let Some(off) = code[pos..].find("use ") {
        let at = pos + off;
        let word_start = at == 0 || !is_ident(bytes[at - 1] as char);
        if !word_start {
            rest.push_str(&code[pos..at + 4]);
            pos = at + 4;
            continue;
        }
        let Some(end) = code[at..].find(';') else {
            break;
        };
        let line_start = code[..at].rfind('\n').map_or(0, |i| i + 1);
        let public = code[line_start..at].contains("pub");
        rest.push_str(&code[pos..at]);
        let tree = code[at + 4..at + end]
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        for p in expand(&tree) {
            // a glob (`use super::*` of a test module) names no item
            if p.last().is_some_and(|s| s == "*") {
                continue;
            }
            paths.push((p, public, at));
        }
        rest.push_str(&" ".repeat(end + 1));
        pos = at + end + 1;
    }
    rest.push_str(&code[pos..]);
    (paths, rest)
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Expands a use tree `a::{b, c::{d, e}}` into its paths.
fn expand(tree: &str) -> Vec<Vec<String>> {
    fn go(prefix: &[String], tree: &str, out: &mut Vec<Vec<String>>) {
        let tree = tree.trim().trim_matches(',').trim();
        if tree.is_empty() {
            return;
        }
        if let Some(open) = tree.find('{') {
            let head: Vec<String> = tree[..open]
                .trim()
                .trim_end_matches("::")
                .split("::")
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect();
            let mut p = prefix.to_vec();
            p.extend(head);
            let inner = &tree[open + 1..tree.rfind('}').unwrap()];
            let mut depth = 0;
            let mut start = 0;
            for (i, c) in inner.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        go(&p, &inner[start..i], out);
                        start = i + 1;
                    }
                    _ => {}
                }
            }
            go(&p, &inner[start..], out);
        } else {
            let leaf = tree.split(" as ").next().unwrap_or(tree);
            let mut p = prefix.to_vec();
            p.extend(leaf.split("::").map(|s| s.trim().to_string()));
            if p.last().is_some_and(|s| s == "self") {
                p.pop();
            }
            out.push(p);
        }
    }
    let mut out = Vec::new();
    go(&[], tree, &mut out);
    out
}

/// Paths `crate::a::b`, `super::a`, `self::a` written out in `code`, with
/// where they stand.
fn inline_paths(code: &str) -> Vec<(Vec<String>, usize)> {
    let mut out = Vec::new();
    let chars: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        if (i == 0 || !is_ident(chars[i - 1])) && is_ident(chars[i]) {
            let start = i;
            while i < chars.len() && (is_ident(chars[i]) || chars[i] == ':') {
                i += 1;
            }
            let word: String = chars[start..i].iter().collect();
            let first = word.split("::").next().unwrap_or("");
            if word.contains("::") && matches!(first, "crate" | "super" | "self") {
                let path = word
                    .split("::")
                    .filter(|s| !s.is_empty())
                    .map(String::from)
                    .collect();
                // byte offset of the word (the code is mostly ASCII)
                let at = chars[..start].iter().map(|c| c.len_utf8()).sum();
                out.push((path, at));
            }
        } else {
            i += 1;
        }
    }
    out
}

/// A path made absolute (from the crate root) for a file of `module`;
/// `None` for paths into other crates. A path that starts with a child
/// module's name (`use bounds::Bounds` in `problem/mod.rs`) is relative.
fn absolute(
    module: &[String],
    path: &[String],
    modules: &BTreeSet<Vec<String>>,
) -> Option<Vec<String>> {
    // a file `a/b.rs` is module [a, b]; `super` is its parent; in `a/mod.rs`
    // (module [a]) `self` is [a]
    let first = path.first()?;
    let (mut base, skip): (Vec<String>, usize) = match first.as_str() {
        "crate" => (vec![], 1),
        "self" => (module.to_vec(), 1),
        "super" => {
            let mut m = module.to_vec();
            m.pop();
            (m, 1)
        }
        _ => {
            let mut child = module.to_vec();
            child.push(first.clone());
            if !modules.contains(&child) {
                return None;
            }
            (module.to_vec(), 0)
        }
    };
    let mut rest = &path[skip..];
    while rest.first().is_some_and(|s| s == "super") {
        base.pop();
        rest = &rest[1..];
    }
    base.extend(rest.iter().cloned());
    Some(base)
}

fn defines(code: &str, item: &str) -> bool {
    [
        "fn", "struct", "enum", "trait", "type", "const", "static", "mod", "union",
    ]
    .iter()
    .any(|kw| {
        let pat = format!("{kw} {item}");
        code.match_indices(&pat).any(|(i, _)| {
            let before = code[..i].chars().last();
            let after = code[i + pat.len()..].chars().next();
            !before.is_some_and(is_ident) && !after.is_some_and(is_ident)
        })
    }) || code.contains(&format!("macro_rules! {item}"))
}

struct Crate {
    files: Vec<File>,
    by_module: BTreeMap<Vec<String>, usize>,
    /// Per file, its use paths (absolute, with the re-export flag).
    uses: Vec<Vec<(Vec<String>, bool)>>,
    inline: Vec<Vec<Vec<String>>>,
}

impl Crate {
    fn load(src: &Path) -> Self {
        let mut files = Vec::new();
        collect(src, src, &mut files);
        let by_module: BTreeMap<Vec<String>, usize> = files
            .iter()
            .enumerate()
            .map(|(i, f)| (f.module.clone(), i))
            .collect();
        let modules: BTreeSet<Vec<String>> = by_module.keys().cloned().collect();
        let mut uses = Vec::new();
        let mut inline = Vec::new();
        for f in &files {
            let mods = inline_modules(&f.code);
            let (paths, rest) = use_paths(&f.code);
            uses.push(
                paths
                    .into_iter()
                    .filter_map(|(p, public, at)| {
                        absolute(&module_at(&f.module, &mods, at), &p, &modules)
                            .map(|a| (a, public))
                    })
                    .collect(),
            );
            inline.push(
                inline_paths(&rest)
                    .into_iter()
                    .filter_map(|(p, at)| absolute(&module_at(&f.module, &mods, at), &p, &modules))
                    .collect(),
            );
        }
        Self {
            files,
            by_module,
            uses,
            inline,
        }
    }

    /// The file that defines what `path` names, following re-exports.
    fn resolve(&self, path: &[String], depth: usize) -> Option<usize> {
        // the longest prefix that is a module with a file
        let mut k = path.len();
        let file = loop {
            if let Some(&f) = self.by_module.get(&path[..k]) {
                break f;
            }
            if k == 0 {
                return None;
            }
            k -= 1;
        };
        let Some(item) = path.get(k) else {
            return Some(file);
        };
        if depth > 8 || defines(&self.files[file].code, item) {
            return Some(file);
        }
        // a re-export of the item in that file
        for (p, _) in &self.uses[file] {
            if p.last() == Some(item) && p.as_slice() != path {
                if let Some(f) = self.resolve(p, depth + 1) {
                    return Some(f);
                }
            }
        }
        Some(file)
    }

    fn edges(&self) -> BTreeMap<usize, BTreeSet<usize>> {
        let mut edges: BTreeMap<usize, BTreeSet<usize>> = BTreeMap::new();
        for i in 0..self.files.len() {
            let paths = self.uses[i].iter().map(|(p, _)| p).chain(&self.inline[i]);
            for p in paths {
                if let Some(j) = self.resolve(p, 0) {
                    if j != i {
                        edges.entry(i).or_default().insert(j);
                    }
                }
            }
        }
        edges
    }
}

/// Strongly connected components (Tarjan), largest first.
fn components(count: usize, edges: &BTreeMap<usize, BTreeSet<usize>>) -> Vec<Vec<usize>> {
    struct State<'a> {
        edges: &'a BTreeMap<usize, BTreeSet<usize>>,
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<usize>,
        next: usize,
        out: Vec<Vec<usize>>,
    }
    fn visit(s: &mut State<'_>, v: usize) {
        s.index[v] = Some(s.next);
        s.low[v] = s.next;
        s.next += 1;
        s.stack.push(v);
        s.on_stack[v] = true;
        let succ: Vec<usize> = s.edges.get(&v).into_iter().flatten().copied().collect();
        for w in succ {
            match s.index[w] {
                None => {
                    visit(s, w);
                    s.low[v] = s.low[v].min(s.low[w]);
                }
                Some(iw) if s.on_stack[w] => s.low[v] = s.low[v].min(iw),
                _ => {}
            }
        }
        if Some(s.low[v]) == s.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = s.stack.pop().unwrap();
                s.on_stack[w] = false;
                comp.push(w);
                if w == v {
                    break;
                }
            }
            s.out.push(comp);
        }
    }
    let mut s = State {
        edges,
        index: vec![None; count],
        low: vec![0; count],
        on_stack: vec![false; count],
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in 0..count {
        if s.index[v].is_none() {
            visit(&mut s, v);
        }
    }
    s.out.sort_by_key(|c| std::cmp::Reverse(c.len()));
    s.out
}

/// The size of the largest circle of files of the crate in `src`, and the
/// import edges of every circle (largest first).
fn largest_circle(src: &Path) -> (usize, String) {
    let krate = Crate::load(src);
    let edges = krate.edges();
    let comps = components(krate.files.len(), &edges);
    let mut report = String::new();
    for comp in comps.iter().filter(|c| c.len() > 1) {
        let names: BTreeSet<usize> = comp.iter().copied().collect();
        report.push_str(&format!("a circle of {}:\n", comp.len()));
        for &f in &names {
            let to: Vec<&str> = edges
                .get(&f)
                .into_iter()
                .flatten()
                .filter(|t| names.contains(t))
                .map(|&t| krate.files[t].path.as_str())
                .collect();
            report.push_str(&format!("  {} -> {}\n", krate.files[f].path, to.join(", ")));
        }
    }
    (comps[0].len(), report)
}

#[test]
fn no_import_circle_of_more_than_two_files() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let (size, report) = largest_circle(&src);
    // the pairs that remain, for `--nocapture`
    println!("{report}");
    assert!(
        size <= 2,
        "{size} files of ilqr-core import each other in a circle:\n{report}"
    );
}

#[test]
fn the_checker_sees_a_circle() {
    // three files that import each other in a circle, and one re-export
    let dir = std::env::temp_dir().join(format!("ilqr-arch-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("m")).unwrap();
    std::fs::write(dir.join("lib.rs"), "mod a; mod m;\npub use m::C;\n").unwrap();
    std::fs::write(dir.join("a.rs"), "use crate::m::b::B;\npub struct A;\n").unwrap();
    std::fs::write(
        dir.join("m/mod.rs"),
        "pub mod b;\npub mod c;\npub use c::C;\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("m/b.rs"),
        "// use crate::a::A; in a comment does not count\npub struct B(super::C);\n",
    )
    .unwrap();
    std::fs::write(dir.join("m/c.rs"), "pub struct C(crate::a::A);\n").unwrap();
    let (size, report) = largest_circle(&dir);
    assert_eq!(size, 3, "{report}");
    std::fs::write(dir.join("m/c.rs"), "pub struct C;\n").unwrap();
    let (size, report) = largest_circle(&dir);
    assert_eq!(size, 1, "{report}");
    std::fs::remove_dir_all(&dir).unwrap();
}
