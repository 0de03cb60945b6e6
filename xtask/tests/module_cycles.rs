//! No module import cycles inside any crate ("one definition of each thing"): within a
//! crate, the top-level modules and their `crate::` (and `super::`) references form a
//! graph, and dependencies point one way. The crate root (`lib.rs`, or `main.rs` of a
//! binary-only crate) is excluded: it declares and re-exports every module.
//!
//! A reference to an item the root re-exports (`use crate::Foo` where the root has
//! `pub use bar::Foo`) counts as a reference to `bar`. `#[cfg(test)]` items (test modules
//! may use anything), comments, doc comments and string literals are ignored. A folder
//! module (`src/foo/mod.rs`, `src/foo/bar.rs`) counts as `foo` in its crate's graph, and
//! its submodules form a graph of their own (named `crate::foo`), rooted at its `mod.rs`.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};

/// PENDING — crates (named by their folder under `crates/`) whose cycles are printed but do
/// not fail the test yet (none: every crate is checked). Remove a crate once its cycles are
/// gone (the test fails if a listed crate has none, so the list stays exact).
const PENDING: &[&str] = &[];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let p = entry.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "target") {
                rust_files(&p, out);
            }
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Tokens: identifiers, `::` and single punctuation; comments and literals are dropped.

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    PathSep,
    Punct(char),
    Literal,
}

fn is_ident_char(c: char) -> bool {
    c == '_' || c.is_alphanumeric()
}

/// Skips a `"…"` string starting at `i` (the opening quote); returns the index after it.
fn skip_string(c: &[char], mut i: usize) -> usize {
    i += 1;
    while i < c.len() {
        match c[i] {
            '\\' => i += 2,
            '"' => return i + 1,
            _ => i += 1,
        }
    }
    i
}

/// Skips a raw string `#…#"…"#…#` whose hashes start at `i`; returns the index after it, or
/// `None` if what follows is not a raw string (a raw identifier `r#name`).
fn skip_raw_string(c: &[char], mut i: usize) -> Option<usize> {
    let mut hashes = 0;
    while i < c.len() && c[i] == '#' {
        hashes += 1;
        i += 1;
    }
    if i >= c.len() || c[i] != '"' {
        return None;
    }
    i += 1;
    while i < c.len() {
        if c[i] == '"'
            && c[i + 1..]
                .iter()
                .take(hashes)
                .filter(|&&h| h == '#')
                .count()
                == hashes
        {
            return Some(i + 1 + hashes);
        }
        i += 1;
    }
    Some(i)
}

fn tokenize(text: &str) -> Vec<Tok> {
    let c: Vec<char> = text.chars().collect();
    let at = |i: usize| c.get(i).copied().unwrap_or('\0');
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        let ch = c[i];
        if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && at(i + 1) == '/' {
            // `//`, `///` and `//!` alike, to the end of the line.
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && at(i + 1) == '*' {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if ch == '"' {
            i = skip_string(&c, i);
            out.push(Tok::Literal);
        } else if ch == '\'' {
            if at(i + 1) == '\\' {
                // An escaped char literal: '\n', '\'', '\u{..}'.
                i += 3;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
                out.push(Tok::Literal);
            } else if at(i + 2) == '\'' {
                i += 3;
                out.push(Tok::Literal);
            } else {
                // A lifetime or label: skip its name.
                i += 1;
                while i < c.len() && is_ident_char(c[i]) {
                    i += 1;
                }
            }
        } else if ch.is_ascii_digit() {
            while i < c.len()
                && (is_ident_char(c[i]) || (c[i] == '.' && at(i + 1).is_ascii_digit()))
            {
                i += 1;
            }
            out.push(Tok::Literal);
        } else if is_ident_char(ch) {
            let start = i;
            while i < c.len() && is_ident_char(c[i]) {
                i += 1;
            }
            let word: String = c[start..i].iter().collect();
            let prefix = matches!(word.as_str(), "r" | "br" | "cr");
            if prefix && at(i) == '#' {
                if let Some(end) = skip_raw_string(&c, i) {
                    i = end;
                    out.push(Tok::Literal);
                } else {
                    // A raw identifier r#name.
                    i += 1;
                    let s = i;
                    while i < c.len() && is_ident_char(c[i]) {
                        i += 1;
                    }
                    out.push(Tok::Ident(c[s..i].iter().collect()));
                }
            } else if prefix && at(i) == '"' {
                i = skip_raw_string(&c, i).unwrap_or(i + 1);
                out.push(Tok::Literal);
            } else if matches!(word.as_str(), "b" | "c") && at(i) == '"' {
                i = skip_string(&c, i);
                out.push(Tok::Literal);
            } else if word == "b" && at(i) == '\'' {
                // A byte literal b'x' or b'\n'.
                i += if at(i + 1) == '\\' { 3 } else { 2 };
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
                out.push(Tok::Literal);
            } else {
                out.push(Tok::Ident(word));
            }
        } else if ch == ':' && at(i + 1) == ':' {
            out.push(Tok::PathSep);
            i += 2;
        } else {
            out.push(Tok::Punct(ch));
            i += 1;
        }
    }
    out
}

fn is_punct(t: Option<&Tok>, p: char) -> bool {
    t == Some(&Tok::Punct(p))
}

fn ident(t: Option<&Tok>) -> Option<&str> {
    match t {
        Some(Tok::Ident(s)) => Some(s),
        _ => None,
    }
}

/// The index after the delimited group opening at `i` (`(`, `[` or `{`).
fn skip_group(t: &[Tok], mut i: usize) -> usize {
    let mut depth = 0i32;
    while i < t.len() {
        match t[i] {
            Tok::Punct('(' | '[' | '{') => depth += 1,
            Tok::Punct(')' | ']' | '}') => {
                depth -= 1;
                if depth == 0 {
                    return i + 1;
                }
            }
            _ => {}
        }
        i += 1;
    }
    i
}

/// Whether the attribute whose `[` is at `i` is a `cfg` that holds only under test
/// (`#[cfg(test)]`, `#[cfg(all(test, …))]`; not `any(test, …)` or `not(test)`), and the
/// index after its `]`.
fn cfg_test_attribute(t: &[Tok], i: usize) -> (bool, usize) {
    let end = skip_group(t, i);
    let inner = &t[i + 1..end.saturating_sub(1)];
    let is_cfg = ident(inner.first()) == Some("cfg");
    let has = |w: &str| inner.iter().any(|x| ident(Some(x)) == Some(w));
    (is_cfg && has("test") && !has("not") && !has("any"), end)
}

/// The tokens without `#[cfg(test)]` items, and the names of the out-of-line modules so
/// removed (`#[cfg(test)] mod tests;`, whose file is a test module). `None` if the file is
/// test-only (`#![cfg(test)]`).
fn without_test_items(t: &[Tok]) -> Option<(Vec<Tok>, Vec<String>)> {
    let mut out = Vec::new();
    let mut test_mods = Vec::new();
    let mut i = 0;
    while i < t.len() {
        if t[i] == Tok::Punct('#')
            && is_punct(t.get(i + 1), '!')
            && is_punct(t.get(i + 2), '[')
            && cfg_test_attribute(t, i + 2).0
        {
            return None;
        }
        if t[i] == Tok::Punct('#') && is_punct(t.get(i + 1), '[') {
            let (test, mut j) = cfg_test_attribute(t, i + 1);
            if test {
                // Further attributes, then the item up to its `;` or its closing `}`.
                while is_punct(t.get(j), '#') && is_punct(t.get(j + 1), '[') {
                    j = skip_group(t, j + 1);
                }
                if ident(t.get(j)) == Some("mod")
                    && let Some(name) = ident(t.get(j + 1))
                    && is_punct(t.get(j + 2), ';')
                {
                    test_mods.push(name.to_string());
                }
                while j < t.len() {
                    match t[j] {
                        Tok::Punct(';') => {
                            j += 1;
                            break;
                        }
                        Tok::Punct('{') => {
                            j = skip_group(t, j);
                            break;
                        }
                        Tok::Punct('(' | '[') => j = skip_group(t, j),
                        _ => j += 1,
                    }
                }
                i = j;
                continue;
            }
        }
        out.push(t[i].clone());
        i += 1;
    }
    Some((out, test_mods))
}

// ---------------------------------------------------------------------------------------
// Paths.

/// The first segments of the use tree (or path) at `i`: `a::X` gives `a`, `{a::X, b}`
/// gives `a` and `b`.
fn first_segments(t: &[Tok], i: usize, out: &mut Vec<String>) {
    match t.get(i) {
        Some(Tok::Ident(s)) => out.push(s.clone()),
        Some(Tok::Punct('{')) => {
            let end = skip_group(t, i);
            let mut j = i + 1;
            let mut at_start = true;
            while j + 1 < end {
                match &t[j] {
                    Tok::Punct(',') => {
                        at_start = true;
                        j += 1;
                    }
                    Tok::Punct('{' | '(' | '[') => {
                        if at_start {
                            first_segments(t, j, out);
                        }
                        at_start = false;
                        j = skip_group(t, j);
                    }
                    _ => {
                        if at_start {
                            first_segments(t, j, out);
                        }
                        at_start = false;
                        j += 1;
                    }
                }
            }
        }
        _ => {}
    }
}

/// The names under the crate root that a module refers to, each with how (`crate::a`,
/// `super::b`): every `crate::` path and every `super::` chain that climbs to the root.
/// `module` is the module's path in the crate (`["foo"]` for `src/foo.rs`, `["foo", "bar"]`
/// for `src/foo/bar.rs`); inline `mod x { … }` blocks extend it.
fn root_references(module: &[String], t: &[Tok]) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut inline: Vec<(String, usize)> = Vec::new();
    let mut i = 0;
    while i < t.len() {
        match &t[i] {
            Tok::Punct('{') => depth += 1,
            Tok::Punct('}') => {
                depth = depth.saturating_sub(1);
                if inline.last().is_some_and(|(_, d)| *d > depth) {
                    inline.pop();
                }
            }
            Tok::Ident(w) if w == "mod" => {
                if let Some(name) = ident(t.get(i + 1))
                    && is_punct(t.get(i + 2), '{')
                {
                    inline.push((name.to_string(), depth + 1));
                }
            }
            Tok::Ident(w)
                if (w == "crate" || w == "super") && t.get(i + 1) == Some(&Tok::PathSep) =>
            {
                // A path's start, not a segment of a longer one.
                if i > 0 && t[i - 1] == Tok::PathSep {
                    i += 1;
                    continue;
                }
                let mut j = i + 2;
                let mut ups = 0;
                if w == "super" {
                    ups = 1;
                    while ident(t.get(j)) == Some("super") && t.get(j + 1) == Some(&Tok::PathSep) {
                        ups += 1;
                        j += 2;
                    }
                }
                // `crate::`, or a `super::` chain that climbs exactly to the root (a shorter
                // one stays inside this top-level module).
                if ups == module.len() + inline.len() || w == "crate" {
                    let mut names = Vec::new();
                    first_segments(t, j, &mut names);
                    let how = if w == "crate" {
                        "crate".to_string()
                    } else {
                        vec!["super"; ups].join("::")
                    };
                    for n in names {
                        out.push((n.clone(), format!("{how}::{n}")));
                    }
                }
                i = j;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

/// Every `use` of a crate root: (the name it binds, the first segment of its path), e.g.
/// `pub use bar::{Foo, baz::Qux as Q};` gives (Foo, bar) and (Q, bar).
fn root_uses(t: &[Tok]) -> Vec<(String, String)> {
    fn tree<'t>(
        t: &'t [Tok],
        mut j: usize,
        first: Option<&'t str>,
        last: Option<&'t str>,
        out: &mut Vec<(String, String)>,
    ) -> usize {
        match t.get(j) {
            Some(Tok::Punct('{')) => {
                j += 1;
                while j < t.len() && !is_punct(t.get(j), '}') {
                    let next = tree(t, j, first, last, out);
                    j = if next == j { j + 1 } else { next };
                    if is_punct(t.get(j), ',') {
                        j += 1;
                    }
                }
                j + 1
            }
            Some(Tok::Ident(seg)) => {
                let head = first.unwrap_or(seg);
                if t.get(j + 1) == Some(&Tok::PathSep) {
                    return tree(t, j + 2, Some(head), Some(seg), out);
                }
                let mut name = if seg == "self" {
                    last.unwrap_or(seg)
                } else {
                    seg
                };
                j += 1;
                if ident(t.get(j)) == Some("as")
                    && let Some(alias) = ident(t.get(j + 1))
                {
                    name = alias;
                    j += 2;
                }
                out.push((name.to_string(), head.to_string()));
                j
            }
            Some(_) => j + 1,
            None => j,
        }
    }
    let mut out = Vec::new();
    for i in 0..t.len() {
        if ident(t.get(i)) == Some("use") {
            let mut j = i + 1;
            while matches!(ident(t.get(j)), Some("crate" | "self"))
                && t.get(j + 1) == Some(&Tok::PathSep)
            {
                j += 2;
            }
            tree(t, j, None, None, &mut out);
        }
    }
    out
}

/// The out-of-line modules a crate root declares (`mod a;`, `pub mod b;`, `pub(crate) mod c;`).
fn declared_modules(t: &[Tok]) -> Vec<String> {
    (0..t.len())
        .filter(|&i| ident(t.get(i)) == Some("mod") && is_punct(t.get(i + 2), ';'))
        .filter_map(|i| ident(t.get(i + 1)).map(str::to_string))
        .collect()
}

/// A module file: its path in the crate and its source text.
type ModuleFile = (Vec<String>, String);

/// For each top-level module, the top-level modules it refers to, each with one reference
/// that shows it.
type Graph = BTreeMap<String, BTreeMap<String, String>>;

/// A crate's module graph from its root's text and its module files, (module path, source
/// text): `["a"]` for `src/a.rs` or `src/a/mod.rs`, `["a", "b"]` for `src/a/b.rs`.
fn module_graph(root_text: &str, files: &[ModuleFile]) -> Graph {
    let Some((root_tokens, _)) = without_test_items(&tokenize(root_text)) else {
        return Graph::new();
    };
    let modules: BTreeSet<String> = declared_modules(&root_tokens).into_iter().collect();
    let re_exports: BTreeMap<String, String> = root_uses(&root_tokens)
        .into_iter()
        .filter(|(_, first)| modules.contains(first))
        .collect();
    // Files of #[cfg(test)] out-of-line modules, by module path.
    let mut test_only: Vec<Vec<String>> = Vec::new();
    let mut parsed = Vec::new();
    for (path, text) in files {
        match without_test_items(&tokenize(text)) {
            None => test_only.push(path.clone()),
            Some((tokens, test_mods)) => {
                for m in test_mods {
                    let mut p = path.clone();
                    p.push(m);
                    test_only.push(p);
                }
                parsed.push((path, tokens));
            }
        }
    }
    let mut graph = Graph::new();
    for m in &modules {
        graph.insert(m.clone(), BTreeMap::new());
    }
    for (path, tokens) in parsed {
        let Some(top) = path.first().filter(|m| modules.contains(*m)) else {
            continue;
        };
        if test_only.iter().any(|p| path.starts_with(p)) {
            continue;
        }
        for (name, how) in root_references(path, &tokens) {
            let target = if modules.contains(&name) {
                Some(&name)
            } else {
                re_exports.get(&name)
            };
            if let Some(target) = target.filter(|t| *t != top) {
                graph
                    .get_mut(top)
                    .expect("every module is a node")
                    .entry(target.clone())
                    .or_insert(how);
            }
        }
    }
    graph
}

/// The strongly connected components of more than one module (Tarjan).
fn components(graph: &Graph) -> Vec<Vec<String>> {
    struct Tarjan<'a> {
        graph: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    impl<'a> Tarjan<'a> {
        fn visit(&mut self, v: &'a str) {
            let graph = self.graph;
            let n = self.index.len();
            self.index.insert(v, n);
            self.low.insert(v, n);
            self.stack.push(v);
            self.on_stack.insert(v);
            for w in graph[v].keys() {
                let w = w.as_str();
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let lw = self.low[w];
                    let lv = self.low.get_mut(v).unwrap();
                    *lv = (*lv).min(lw);
                } else if self.on_stack.contains(w) {
                    let iw = self.index[w];
                    let lv = self.low.get_mut(v).unwrap();
                    *lv = (*lv).min(iw);
                }
            }
            if self.low[v] == self.index[v] {
                let mut scc = Vec::new();
                loop {
                    let w = self.stack.pop().unwrap();
                    self.on_stack.remove(w);
                    scc.push(w.to_string());
                    if w == v {
                        break;
                    }
                }
                if scc.len() > 1 {
                    scc.sort();
                    self.out.push(scc);
                }
            }
        }
    }
    let mut t = Tarjan {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !t.index.contains_key(v.as_str()) {
            t.visit(v);
        }
    }
    t.out.sort();
    t.out
}

/// The cycles of `graph`: for every edge inside a strongly connected component, the
/// shortest cycle through it, starting at its alphabetically first module (so every edge
/// that closes a cycle is shown), e.g. `["controller", "law", "controller"]`.
fn cycles(graph: &Graph) -> Vec<Vec<String>> {
    let mut found = BTreeSet::new();
    for scc in components(graph) {
        let inside: BTreeSet<&str> = scc.iter().map(String::as_str).collect();
        for u in &scc {
            for v in graph[u].keys().filter(|v| inside.contains(v.as_str())) {
                let v = v.as_str();
                // Shortest path v -> u inside the component, by breadth-first search.
                let mut prev: BTreeMap<&str, &str> = BTreeMap::new();
                let mut queue = VecDeque::from([v]);
                while let Some(x) = queue.pop_front() {
                    if x == u {
                        break;
                    }
                    for y in graph[x].keys().map(String::as_str) {
                        if inside.contains(y) && y != v && !prev.contains_key(y) {
                            prev.insert(y, x);
                            queue.push_back(y);
                        }
                    }
                }
                let mut back = vec![u.as_str()];
                while *back.last().unwrap() != v {
                    back.push(prev[back.last().unwrap()]);
                }
                back.reverse(); // v … u
                let mut cycle: Vec<&str> = std::iter::once(u.as_str()).chain(back).collect();
                cycle.pop(); // u v … (u again dropped)
                let start = (0..cycle.len()).min_by_key(|&k| cycle[k]).unwrap();
                cycle.rotate_left(start);
                cycle.push(cycle[0]);
                found.insert(cycle.into_iter().map(str::to_string).collect::<Vec<_>>());
            }
        }
    }
    found.into_iter().collect()
}

/// A crate's cycles, each as `a -> b -> a`, followed by the references behind its edges.
fn describe(krate: &str, graph: &Graph) -> Vec<String> {
    cycles(graph)
        .iter()
        .map(|c| {
            let edges: Vec<String> = c
                .windows(2)
                .map(|w| format!("{} -> {}: {}", w[0], w[1], graph[&w[0]][&w[1]]))
                .collect();
            format!("{krate}: {} ({})", c.join(" -> "), edges.join("; "))
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// The workspace.

/// A crate root that declares modules.
struct Crate {
    /// The crate's folder (`amca`), or `folder/main.rs` for a binary beside a library.
    name: String,
    /// The root's source text.
    root: String,
    /// Its module files.
    files: Vec<ModuleFile>,
}

fn workspace_crates() -> Vec<Crate> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root().join("crates"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join("Cargo.toml").is_file())
        .collect();
    dirs.push(root().join("xtask"));
    dirs.sort();
    let mut out = Vec::new();
    for dir in dirs {
        let folder = dir.file_name().unwrap().to_string_lossy().to_string();
        let src = dir.join("src");
        let has_lib = src.join("lib.rs").is_file();
        for root_file in ["lib.rs", "main.rs"] {
            let Ok(root_text) = std::fs::read_to_string(src.join(root_file)) else {
                continue;
            };
            let modules = declared_modules(&tokenize(&root_text));
            if modules.is_empty() {
                continue;
            }
            let mut files = Vec::new();
            for m in &modules {
                let mut paths = Vec::new();
                let flat = src.join(format!("{m}.rs"));
                if flat.is_file() {
                    paths.push(flat);
                }
                if src.join(m).is_dir() {
                    rust_files(&src.join(m), &mut paths);
                }
                for p in paths {
                    let rel = p.strip_prefix(&src).unwrap().with_extension("");
                    let mut path: Vec<String> = rel
                        .components()
                        .map(|c| c.as_os_str().to_string_lossy().to_string())
                        .collect();
                    if path.len() > 1 && path.last().is_some_and(|l| l == "mod") {
                        path.pop();
                    }
                    files.push((path, std::fs::read_to_string(&p).unwrap()));
                }
            }
            let name = if root_file == "main.rs" && has_lib {
                format!("{folder}/main.rs")
            } else {
                folder.clone()
            };
            // A folder module's own submodules form a graph of their own, rooted at its
            // mod.rs (`super::x` from `foo/y.rs` is a reference to `foo/x.rs`).
            for m in &modules {
                let Ok(mod_text) = std::fs::read_to_string(src.join(m).join("mod.rs")) else {
                    continue;
                };
                let inner: Vec<ModuleFile> = files
                    .iter()
                    .filter(|(path, _)| path.len() > 1 && path[0] == *m)
                    .map(|(path, text)| (path[1..].to_vec(), text.clone()))
                    .collect();
                out.push(Crate {
                    name: format!("{name}::{m}"),
                    root: mod_text,
                    files: inner,
                });
            }
            out.push(Crate {
                name,
                root: root_text,
                files,
            });
        }
    }
    out
}

#[test]
fn no_module_cycles_inside_any_crate() {
    let crates = workspace_crates();
    let names: Vec<&str> = crates.iter().map(|c| c.name.as_str()).collect();
    for p in PENDING {
        assert!(
            names.contains(p),
            "PENDING names {p}, which is no crate with modules"
        );
    }
    let mut failures = Vec::new();
    let mut edges = 0;
    for Crate { name, root, files } in &crates {
        let graph = module_graph(root, files);
        edges += graph.values().map(BTreeMap::len).sum::<usize>();
        let found = describe(name, &graph);
        if PENDING.contains(&name.as_str()) {
            for line in &found {
                eprintln!("pending: {line}");
            }
            if found.is_empty() {
                failures.push(format!(
                    "{name} has no module cycle any more: remove it from PENDING"
                ));
            }
        } else {
            failures.extend(found);
        }
    }
    // The check can fail: the crates' modules do refer to each other, and so do the
    // submodules of a folder module.
    for krate in ["amca", "robot-model", "sim", "xtask", "study::sweep"] {
        assert!(names.contains(&krate), "{krate} not found");
    }
    assert!(edges > 20, "only {edges} edges between modules");
    assert!(
        failures.is_empty(),
        "module import cycles (make dependencies point one way):\n{}",
        failures.join("\n")
    );
}

#[test]
fn the_parser_finds_cycles_and_ignores_tests_comments_and_strings() {
    let lib = "//! Docs naming crate::c.\nmod a;\npub mod b;\nmod c;\nmod d;\nmod e;\nmod f;\n\
               pub use a::{Alpha, inner::Beta as B};\npub use b::Gamma;\nuse nalgebra;\n\
               #[cfg(test)]\nmod tests;\n";
    let file = |p: &[&str], text: &str| -> (Vec<String>, String) {
        (p.iter().map(|s| s.to_string()).collect(), text.to_string())
    };
    // a -> b through a group, b -> a through a root re-export in an expression.
    let files = vec![
        file(
            &["a"],
            "use crate::{b::Gamma, nalgebra};\npub struct Alpha;\n",
        ),
        file(
            &["b"],
            "pub fn f() -> usize { let _ = crate::B::new(); 'x'.len_utf8() }\n",
        ),
        // c: only comments, doc comments, strings and a test module refer to others.
        file(
            &["c"],
            "//! Uses [`crate::a::Alpha`].\n/// See crate::b.\n// crate::d\n/* crate::e */\n\
             const S: &str = \"crate::a\";\nconst R: &str = r#\"crate::b\"#;\n\
             fn f<'a>(x: &'a str) -> char { let _ = x; '\\'' }\n\
             #[cfg(test)]\nmod tests {\n    use crate::a::Alpha;\n    use super::super::b;\n}\n",
        ),
        // d's submodule: super::x is d's own, super::super::e the sibling e.
        file(&["d"], "mod sub;\n"),
        file(
            &["d", "sub"],
            "use super::helper;\nuse super::super::e::E;\n",
        ),
        // e: an inline module climbs with super to e, then the root's c.
        file(
            &["e"],
            "pub struct E;\nmod inner { use super::E; use super::super::c::X; }\n",
        ),
        // f: a cfg that also holds outside tests is no test item.
        file(
            &["f"],
            "#[cfg(any(test, feature = \"x\"))]\nuse crate::a::Alpha;\n",
        ),
    ];
    let graph = module_graph(lib, &files);
    let targets = |m: &str| graph[m].keys().cloned().collect::<Vec<_>>();
    assert_eq!(targets("a"), ["b"]);
    assert_eq!(targets("b"), ["a"]);
    assert!(targets("c").is_empty(), "{:?}", graph["c"]);
    assert_eq!(targets("d"), ["e"]);
    assert_eq!(targets("e"), ["c"]);
    assert_eq!(targets("f"), ["a"]);
    assert_eq!(graph["b"]["a"], "crate::B");
    assert_eq!(cycles(&graph), [["a", "b", "a"]]);
    assert_eq!(
        describe("demo", &graph),
        ["demo: a -> b -> a (a -> b: crate::b; b -> a: crate::B)"]
    );
    // A three-module cycle with a chord: both cycles through the chord are listed.
    let mut g = Graph::new();
    for (u, vs) in [
        ("x", &["y"][..]),
        ("y", &["z", "x"][..]),
        ("z", &["x"][..]),
        ("w", &["x"][..]),
    ] {
        g.insert(
            u.into(),
            vs.iter().map(|v| (v.to_string(), String::new())).collect(),
        );
    }
    assert_eq!(components(&g), [["x", "y", "z"]]);
    assert_eq!(cycles(&g), [vec!["x", "y", "x"], vec!["x", "y", "z", "x"]]);
}
