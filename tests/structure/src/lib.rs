//! Reads the workspace's Rust sources as text and answers two questions
//! about their shape: which modules and files import which (to find import
//! cycles), and how long each function is. A lexer that knows comments,
//! strings, raw strings and char literals is all it needs: paths are
//! `crate::`, `super::` and `self::` followed by names, and a function is
//! `fn NAME` up to its matching brace.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One token of Rust source, as far as these checks care.
#[derive(Clone, Debug, PartialEq)]
pub enum Token {
    Ident(String),
    /// Any punctuation character (`::` is two `:`).
    Punct(char),
}

/// A token and the 1-based line it starts on.
#[derive(Clone, Debug, PartialEq)]
pub struct Located {
    pub token: Token,
    pub line: usize,
}

/// The tokens of `src`, with comments, string and char literals and
/// numbers left out (lifetimes too: `'a` is not a char literal).
pub fn tokenize(src: &str) -> Vec<Located> {
    let c: Vec<char> = src.chars().collect();
    let (mut out, mut i, mut line) = (Vec::new(), 0, 1);
    while i < c.len() {
        let start_line = line;
        let ch = c[i];
        let next = c.get(i + 1).copied();
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && next == Some('*') {
            i = skip_block_comment(&c, i, &mut line);
        } else if ch == '"' {
            i = skip_string(&c, i + 1, 0, &mut line);
        } else if (ch == 'r' || ch == 'b') && raw_string_start(&c, i).is_some() {
            let (hashes, body) = raw_string_start(&c, i).expect("checked");
            i = skip_string(&c, body, hashes, &mut line);
        } else if ch == 'b' && next == Some('\'') {
            i = skip_char(&c, i + 1);
        } else if ch == '\'' {
            i = skip_char_or_lifetime(&c, i);
        } else if ch.is_ascii_digit() {
            while i < c.len()
                && (c[i].is_alphanumeric()
                    || c[i] == '_'
                    || c[i] == '.' && c.get(i + 1).is_some_and(|d| d.is_ascii_digit()))
            {
                i += 1;
            }
        } else if ch.is_alphabetic() || ch == '_' {
            let s = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            let word: String = c[s..i].iter().collect();
            out.push(Located {
                token: Token::Ident(word.trim_start_matches("r#").to_string()),
                line: start_line,
            });
        } else {
            out.push(Located {
                token: Token::Punct(ch),
                line: start_line,
            });
            i += 1;
        }
    }
    out
}

fn skip_block_comment(c: &[char], mut i: usize, line: &mut usize) -> usize {
    let mut depth = 0;
    while i < c.len() {
        if c[i] == '/' && c.get(i + 1) == Some(&'*') {
            depth += 1;
            i += 2;
        } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
            depth -= 1;
            i += 2;
            if depth == 0 {
                return i;
            }
        } else {
            *line += usize::from(c[i] == '\n');
            i += 1;
        }
    }
    i
}

/// `r"`, `r#"`, `br"`, `br#"`…: the number of hashes and where the body starts.
fn raw_string_start(c: &[char], i: usize) -> Option<(usize, usize)> {
    let mut j = i;
    if c[j] == 'b' {
        j += 1;
    }
    if c.get(j) != Some(&'r') {
        return None;
    }
    j += 1;
    let hashes = c[j..].iter().take_while(|&&h| h == '#').count();
    (c.get(j + hashes) == Some(&'"')).then_some((hashes, j + hashes + 1))
}

/// Past a string body starting at `i` (after its opening quote), closed by
/// a quote and `hashes` hashes; escapes count only in ordinary strings.
fn skip_string(c: &[char], mut i: usize, hashes: usize, line: &mut usize) -> usize {
    while i < c.len() {
        match c[i] {
            '\\' if hashes == 0 => i += 2,
            '"' if c[i + 1..].iter().take(hashes).filter(|&&h| h == '#').count() == hashes => {
                return i + 1 + hashes;
            }
            ch => {
                *line += usize::from(ch == '\n');
                i += 1;
            }
        }
    }
    i
}

fn skip_char(c: &[char], i: usize) -> usize {
    // `i` is the opening quote.
    let mut j = i + 1;
    if c.get(j) == Some(&'\\') {
        j += 2;
    } else {
        j += 1;
    }
    while j < c.len() && c[j] != '\'' {
        j += 1;
    }
    j + 1
}

fn skip_char_or_lifetime(c: &[char], i: usize) -> usize {
    // A char literal closes within a few characters; a lifetime does not.
    if c.get(i + 1) == Some(&'\\') || c.get(i + 2) == Some(&'\'') {
        return skip_char(c, i);
    }
    let mut j = i + 1;
    while j < c.len() && (c[j].is_alphanumeric() || c[j] == '_') {
        j += 1;
    }
    j
}

/// The tokens of `tokens` less every `#[cfg(test)]` item (test modules
/// may import what the code they test may not).
pub fn without_test_items(tokens: &[Located]) -> Vec<Located> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < tokens.len() {
        if is_cfg_test(&tokens[i..]) {
            i = end_of_item(tokens, i + 7);
        } else {
            out.push(tokens[i].clone());
            i += 1;
        }
    }
    out
}

fn is_cfg_test(t: &[Located]) -> bool {
    let want = [
        Token::Punct('#'),
        Token::Punct('['),
        Token::Ident("cfg".into()),
        Token::Punct('('),
        Token::Ident("test".into()),
        Token::Punct(')'),
        Token::Punct(']'),
    ];
    t.len() >= want.len() && t.iter().zip(&want).all(|(a, b)| a.token == *b)
}

/// Past the item that starts at `i`: to its `;` or its matching `}`.
fn end_of_item(tokens: &[Located], mut i: usize) -> usize {
    while i < tokens.len() {
        match tokens[i].token {
            Token::Punct(';') => return i + 1,
            Token::Punct('{') => return matching_brace(tokens, i) + 1,
            _ => i += 1,
        }
    }
    i
}

/// The index of the `}` that closes the `{` at `open`.
fn matching_brace(tokens: &[Located], open: usize) -> usize {
    let mut depth = 0usize;
    for (j, t) in tokens.iter().enumerate().skip(open) {
        match t.token {
            Token::Punct('{') => depth += 1,
            Token::Punct('}') => {
                depth -= 1;
                if depth == 0 {
                    return j;
                }
            }
            _ => {}
        }
    }
    tokens.len() - 1
}

/// A function: its name, first line and length in lines.
#[derive(Clone, Debug, PartialEq)]
pub struct Function {
    pub name: String,
    pub line: usize,
    pub lines: usize,
}

/// Every function with a body in `tokens`, from `fn` to its closing brace.
pub fn functions(tokens: &[Located]) -> Vec<Function> {
    let mut out = Vec::new();
    for (i, t) in tokens.iter().enumerate() {
        let (Token::Ident(kw), Some(Token::Ident(name))) = (&t.token, tokens.get(i + 1).map(|n| &n.token)) else {
            continue;
        };
        if kw != "fn" {
            continue;
        }
        let mut parens = 0i32;
        for j in i + 2..tokens.len() {
            match tokens[j].token {
                Token::Punct('(') => parens += 1,
                Token::Punct(')') => parens -= 1,
                Token::Punct(';') if parens == 0 => break,
                Token::Punct('{') if parens == 0 => {
                    let end = matching_brace(tokens, j);
                    out.push(Function {
                        name: name.clone(),
                        line: t.line,
                        lines: tokens[end].line - t.line + 1,
                    });
                    break;
                }
                _ => {}
            }
        }
    }
    out
}

/// A module path inside a crate (`["scene", "accel"]`; the root is empty).
pub type ModPath = Vec<String>;

/// The module path of source file `file` of a crate whose sources are in
/// `src` (`lib.rs`/`main.rs` the root, `x/mod.rs` and `x.rs` module `x`).
pub fn module_of(src: &Path, file: &Path) -> ModPath {
    let rel = file.strip_prefix(src).expect("file under src");
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let last = parts.pop().expect("a file name");
    let stem = last.trim_end_matches(".rs");
    if !matches!(stem, "mod" | "lib" | "main") || !parts.is_empty() && stem != "mod" {
        parts.push(stem.to_string());
    }
    parts
}

/// The absolute paths (from the crate root) that the tokens of a file of
/// module `here` name with `crate::`, `super::` or `self::`, `use` trees
/// expanded. A glob (`use super::*`) names only its module, so what it
/// brings in is not seen: the checked crates use globs in test modules
/// alone, which the checks leave out.
pub fn referenced_paths(tokens: &[Located], here: &ModPath) -> Vec<ModPath> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < tokens.len() {
        let preceded_by_path = i >= 1 && tokens[i - 1].token == Token::Punct(':');
        match &tokens[i].token {
            Token::Ident(w) if !preceded_by_path && matches!(w.as_str(), "crate" | "super" | "self") => {
                let mut base: ModPath = match w.as_str() {
                    "crate" => Vec::new(),
                    _ => here.clone(),
                };
                let mut j = i;
                if w == "super" {
                    base.pop();
                }
                // Further `super::` steps.
                while is_sep(tokens, j + 1) && ident_at(tokens, j + 3) == Some("super") {
                    base.pop();
                    j += 3;
                }
                i = path_tree(tokens, j + 1, base, &mut out);
            }
            _ => i += 1,
        }
    }
    out
}

fn is_sep(tokens: &[Located], i: usize) -> bool {
    tokens.get(i).map(|t| &t.token) == Some(&Token::Punct(':'))
        && tokens.get(i + 1).map(|t| &t.token) == Some(&Token::Punct(':'))
}

fn ident_at(tokens: &[Located], i: usize) -> Option<&str> {
    match tokens.get(i).map(|t| &t.token) {
        Some(Token::Ident(w)) => Some(w),
        _ => None,
    }
}

/// Reads `::a::b`, `::{a, b::c}` … after a path prefix `base`, pushing
/// each full path; returns the index after it.
fn path_tree(tokens: &[Located], mut i: usize, mut base: ModPath, out: &mut Vec<ModPath>) -> usize {
    while is_sep(tokens, i) {
        i += 2;
        if let Some(w) = ident_at(tokens, i) {
            if w != "self" {
                base.push(w.to_string());
            }
            i += 1;
        } else if tokens.get(i).map(|t| &t.token) == Some(&Token::Punct('{')) {
            i += 1;
            loop {
                match tokens.get(i).map(|t| &t.token) {
                    Some(Token::Punct('}')) | None => return i + 1,
                    Some(Token::Punct(',')) => i += 1,
                    Some(Token::Ident(w)) => {
                        let mut p = base.clone();
                        if w != "self" {
                            p.push(w.clone());
                        }
                        i = path_tree(tokens, i + 1, p, out);
                        // `as NAME`
                        if ident_at(tokens, i) == Some("as") {
                            i += 2;
                        }
                    }
                    Some(_) => i += 1,
                }
            }
        } else {
            break;
        }
    }
    out.push(base);
    i
}

/// One crate's sources: each file's module and the modules it imports.
#[derive(Debug, Default)]
pub struct CrateGraph {
    /// Module of each file, and the modules its code names.
    pub imports: BTreeMap<ModPath, BTreeSet<ModPath>>,
}

impl CrateGraph {
    /// Reads every `.rs` file under `src` (a crate's `src` folder).
    pub fn read(src: &Path) -> std::io::Result<CrateGraph> {
        let files = rust_files(src)?;
        let modules: BTreeSet<ModPath> = files.iter().map(|f| module_of(src, f)).collect();
        let mut imports = BTreeMap::new();
        for f in &files {
            let here = module_of(src, f);
            let tokens = without_test_items(&tokenize(&std::fs::read_to_string(f)?));
            let targets = referenced_paths(&tokens, &here)
                .into_iter()
                .map(|p| longest_module(&modules, &p))
                .collect();
            imports.insert(here, targets);
        }
        Ok(CrateGraph { imports })
    }

    /// Every import cycle: for each module, the import graph between its
    /// children (a child standing for everything under it), and the
    /// cycles of that graph, each as its members' paths.
    pub fn cycles(&self) -> Vec<Vec<ModPath>> {
        let mut edges: BTreeMap<ModPath, BTreeSet<ModPath>> = BTreeMap::new();
        for (from, targets) in &self.imports {
            for to in targets {
                let common = from.iter().zip(to).take_while(|(a, b)| a == b).count();
                if common < from.len() && common < to.len() {
                    edges
                        .entry(from[..=common].to_vec())
                        .or_default()
                        .insert(to[..=common].to_vec());
                }
            }
        }
        strongly_connected(&edges).into_iter().filter(|c| c.len() > 1).collect()
    }
}

fn longest_module(modules: &BTreeSet<ModPath>, path: &ModPath) -> ModPath {
    (0..=path.len())
        .rev()
        .map(|n| path[..n].to_vec())
        .find(|p| modules.contains(p))
        .unwrap_or_default()
}

/// Every `.rs` file under `dir`, sorted.
pub fn rust_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let p = entry?.path();
        if p.is_dir() {
            out.extend(rust_files(&p)?);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

/// Tarjan's strongly connected components of `edges`.
fn strongly_connected(edges: &BTreeMap<ModPath, BTreeSet<ModPath>>) -> Vec<Vec<ModPath>> {
    struct State<'a> {
        edges: &'a BTreeMap<ModPath, BTreeSet<ModPath>>,
        index: BTreeMap<&'a ModPath, (usize, usize)>,
        stack: Vec<&'a ModPath>,
        on_stack: BTreeSet<&'a ModPath>,
        out: Vec<Vec<ModPath>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a ModPath) {
        let n = s.index.len();
        s.index.insert(v, (n, n));
        s.stack.push(v);
        s.on_stack.insert(v);
        for w in s.edges.get(v).into_iter().flatten() {
            if !s.index.contains_key(w) {
                visit(s, w);
                let low = s.index[w].1.min(s.index[v].1);
                s.index.get_mut(v).expect("visited").1 = low;
            } else if s.on_stack.contains(w) {
                let low = s.index[w].0.min(s.index[v].1);
                s.index.get_mut(v).expect("visited").1 = low;
            }
        }
        if s.index[v].0 == s.index[v].1 {
            let mut component = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                component.push(w.clone());
                if w == v {
                    break;
                }
            }
            component.sort();
            s.out.push(component);
        }
    }
    let mut s = State {
        edges,
        index: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        out: Vec::new(),
    };
    let nodes: BTreeSet<&ModPath> = edges.iter().flat_map(|(k, v)| std::iter::once(k).chain(v)).collect();
    for v in nodes {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn idents(src: &str) -> Vec<String> {
        tokenize(src)
            .into_iter()
            .filter_map(|t| match t.token {
                Token::Ident(w) => Some(w),
                Token::Punct(_) => None,
            })
            .collect()
    }

    #[test]
    fn comments_strings_and_chars_are_not_code() {
        let src = "a // crate::x\n/* b /* nested */ c */ d \"e \\\" f\" r#\"g \" x\"# h 'i' '\\'' j<'k> b'l' m";
        assert_eq!(idents(src), ["a", "d", "h", "j", "m"]);
    }

    #[test]
    fn use_trees_and_inline_paths_resolve_from_the_crate_root() {
        let here: ModPath = vec!["integrator".into(), "hybrid".into()];
        let src = "use crate::{scene::{Scene, accel::Accel as A}, photon}; use super::direct::x; fn f() { crate::rng::Rng::new(); self::y(); }";
        let got = referenced_paths(&tokenize(src), &here);
        let want: Vec<ModPath> = [
            "scene::Scene",
            "scene::accel::Accel",
            "photon",
            "integrator::direct::x",
            "rng::Rng::new",
            "integrator::hybrid::y",
        ]
        .iter()
        .map(|p| p.split("::").map(String::from).collect())
        .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn test_modules_are_left_out_and_functions_are_measured() {
        let src =
            "fn a() {\n  if x { y }\n}\n#[cfg(test)]\nmod tests {\n fn b() {}\n}\nfn c();\nfn d(x: u8) -> u8 { x }\n";
        let t = without_test_items(&tokenize(src));
        let f = functions(&t);
        let got: Vec<(&str, usize, usize)> = f.iter().map(|f| (f.name.as_str(), f.line, f.lines)).collect();
        assert_eq!(got, [("a", 1, 3), ("d", 9, 1)]);
    }

    #[test]
    fn a_cycle_between_siblings_is_found_and_a_parent_child_pair_is_not() {
        let p = |s: &str| -> ModPath { s.split("::").filter(|x| !x.is_empty()).map(String::from).collect() };
        let mut g = CrateGraph::default();
        g.imports.insert(p(""), [p("a")].into());
        g.imports.insert(p("a"), [p("a::x"), p("")].into());
        g.imports.insert(p("a::x"), [p("a::y"), p("a")].into());
        g.imports.insert(p("a::y"), [p("a::x"), p("b")].into());
        g.imports.insert(p("b"), [p("c")].into());
        g.imports.insert(p("c"), [].into());
        assert_eq!(g.cycles(), vec![vec![p("a::x"), p("a::y")]]);
        g.imports.insert(p("c"), [p("a::x")].into());
        assert_eq!(g.cycles().len(), 2, "{:?}", g.cycles());
    }
}
