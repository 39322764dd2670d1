//! The module dependency graph of both crates (`solver/src`, `harness/src`) has no cycle.
//!
//! A module is a file or a directory: `fem/mesh.rs` is `fem::mesh`, `fem/mod.rs` (or
//! `fem.rs`) is `fem`, `lib.rs` the crate root. Module A depends on module B when A names B
//! (or an item of B) by a crate-relative path: a `use crate::…`/`use super::…`/`use self::…`
//! line, or such a path written out in code or inside a macro call (`crate::x::f()`,
//! `super::progress(…)` in a `format!`). A `pub use` re-export is followed to the module
//! that defines the item. Items under `#[cfg(test)]` are ignored: a test may reach anywhere.
//!
//! The graph is judged level by level, as the directory tree shows the architecture: inside
//! every directory (and at the crate root) the dependencies between its children, each child
//! standing for everything below it, must be acyclic. So `scene` ↔ `suites` is a cycle at
//! the root even when it runs between files deep inside each (`scene/run.rs` → `suites`,
//! `suites/cylinder_shear.rs` → `scene`), and `linsolve/faer_lu.rs` ↔ `linsolve/metis.rs` one
//! inside `linsolve`. A directory's own `mod.rs` is its interface: its dependencies on its
//! children and theirs on it are not edges between siblings (the trait in `mod.rs` and the
//! back end in a child that implements it are one module to the outside); a re-export in
//! `mod.rs` is followed to the child that defines the item, so it cannot hide a sibling
//! cycle.
//!
//! The file is parsed with `syn` (a Rust parser), not by matching lines, so a path inside a
//! string, a comment or a `#[cfg(test)]` block is not mistaken for a dependency.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use proc_macro2::{TokenStream, TokenTree};
use syn::visit::Visit;

type ModPath = Vec<String>;

/// Every module file under `src`, by module path.
fn module_files(src: &Path) -> BTreeMap<ModPath, PathBuf> {
    fn walk(dir: &Path, prefix: &ModPath, out: &mut BTreeMap<ModPath, PathBuf>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
            .map(|e| e.expect("a directory entry").path())
            .collect();
        entries.sort();
        for p in entries {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                let mut sub = prefix.clone();
                sub.push(name);
                walk(&p, &sub, out);
            } else if let Some(stem) = name.strip_suffix(".rs") {
                let mut m = prefix.clone();
                match stem {
                    "mod" | "lib" | "main" if prefix.is_empty() || stem == "mod" => {
                        if stem == "main" {
                            m.push("main".into()); // the binary: a leaf that uses the library
                        }
                    }
                    _ => m.push(stem.to_string()),
                }
                out.insert(m, p);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(src, &Vec::new(), &mut out);
    out
}

fn is_cfg_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("cfg")
            && a.meta
                .require_list()
                .is_ok_and(|l| l.tokens.to_string().trim() == "test")
    })
}

/// A crate-relative path found in a module, with the text it came from (for the message).
#[derive(Debug, Clone)]
struct Reference {
    /// Absolute segments (after `crate`).
    path: ModPath,
    text: String,
}

/// The paths a module's code names, and its `pub use` re-exports (name → absolute path).
#[derive(Default)]
struct Collector {
    /// The file's module plus the inline `mod x { … }` it is inside.
    here: ModPath,
    refs: Vec<Reference>,
    reexports: BTreeMap<String, ModPath>,
    /// Every module of the crate: a path whose first segment is a child module of `here`
    /// (`run::run` in `scene/mod.rs`) names that child.
    modules: BTreeSet<ModPath>,
}

impl Collector {
    /// `crate::a::b`, `super::a`, `self::a` → absolute segments; None for other paths.
    fn absolute(&self, segs: &[String]) -> Option<ModPath> {
        let mut it = segs.iter().peekable();
        let mut base: ModPath = match it.peek().map(|s| s.as_str()) {
            Some("crate") => {
                it.next();
                Vec::new()
            }
            Some("self") => {
                it.next();
                self.here.clone()
            }
            Some("super") => self.here.clone(),
            Some(first) => {
                let mut child = self.here.clone();
                child.push(first.to_string());
                if !self.modules.contains(&child) {
                    return None;
                }
                self.here.clone()
            }
            None => return None,
        };
        while it.peek().map(|s| s.as_str()) == Some("super") {
            it.next();
            base.pop()?;
        }
        base.extend(it.cloned());
        Some(base)
    }

    fn push(&mut self, segs: &[String]) {
        if let Some(path) = self.absolute(segs) {
            self.refs.push(Reference {
                path,
                text: segs.join("::"),
            });
        }
    }

    /// Expands a use tree into its paths (a glob ends its path).
    fn use_paths(tree: &syn::UseTree, prefix: &mut Vec<String>, out: &mut Vec<(ModPath, String)>) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.to_string());
                Self::use_paths(&p.tree, prefix, out);
                prefix.pop();
            }
            syn::UseTree::Name(n) => {
                let name = n.ident.to_string();
                let mut full = prefix.clone();
                if name != "self" {
                    full.push(name.clone());
                }
                let visible = if name == "self" {
                    prefix.last().cloned().unwrap_or_default()
                } else {
                    name
                };
                out.push((full, visible));
            }
            syn::UseTree::Rename(r) => {
                let mut full = prefix.clone();
                if r.ident != "self" {
                    full.push(r.ident.to_string());
                }
                out.push((full, r.rename.to_string()));
            }
            syn::UseTree::Glob(_) => out.push((prefix.clone(), "*".into())),
            syn::UseTree::Group(g) => {
                for t in &g.items {
                    Self::use_paths(t, prefix, out);
                }
            }
        }
    }

    /// `crate :: a :: b` sequences in a macro's tokens (format!, json!, vec!, …).
    fn macro_tokens(&mut self, tokens: TokenStream) {
        let trees: Vec<TokenTree> = tokens.into_iter().collect();
        let mut i = 0;
        while i < trees.len() {
            match &trees[i] {
                TokenTree::Group(g) => self.macro_tokens(g.stream()),
                TokenTree::Ident(id) if ["crate", "super", "self"].contains(&&*id.to_string()) => {
                    let mut segs = vec![id.to_string()];
                    let mut j = i + 1;
                    // `::` is two joint ':' puncts, then an identifier
                    while j + 2 < trees.len() + 1 {
                        let colons = matches!((&trees.get(j), &trees.get(j + 1)),
                            (Some(TokenTree::Punct(a)), Some(TokenTree::Punct(b)))
                                if a.as_char() == ':' && b.as_char() == ':');
                        match (colons, trees.get(j + 2)) {
                            (true, Some(TokenTree::Ident(next))) => {
                                segs.push(next.to_string());
                                j += 3;
                            }
                            _ => break,
                        }
                    }
                    if segs.len() > 1 {
                        self.push(&segs);
                    }
                    i = j;
                    continue;
                }
                _ => {}
            }
            i += 1;
        }
    }
}

impl<'ast> Visit<'ast> for Collector {
    fn visit_item(&mut self, item: &'ast syn::Item) {
        let attrs: &[syn::Attribute] = match item {
            syn::Item::Const(i) => &i.attrs,
            syn::Item::Enum(i) => &i.attrs,
            syn::Item::Fn(i) => &i.attrs,
            syn::Item::Impl(i) => &i.attrs,
            syn::Item::Macro(i) => &i.attrs,
            syn::Item::Mod(i) => &i.attrs,
            syn::Item::Static(i) => &i.attrs,
            syn::Item::Struct(i) => &i.attrs,
            syn::Item::Trait(i) => &i.attrs,
            syn::Item::Type(i) => &i.attrs,
            syn::Item::Union(i) => &i.attrs,
            syn::Item::Use(i) => &i.attrs,
            _ => &[],
        };
        if is_cfg_test(attrs) {
            return;
        }
        syn::visit::visit_item(self, item);
    }

    fn visit_impl_item(&mut self, item: &'ast syn::ImplItem) {
        let attrs: &[syn::Attribute] = match item {
            syn::ImplItem::Const(i) => &i.attrs,
            syn::ImplItem::Fn(i) => &i.attrs,
            syn::ImplItem::Type(i) => &i.attrs,
            syn::ImplItem::Macro(i) => &i.attrs,
            _ => &[],
        };
        if !is_cfg_test(attrs) {
            syn::visit::visit_impl_item(self, item);
        }
    }

    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        if m.content.is_some() {
            self.here.push(m.ident.to_string());
            syn::visit::visit_item_mod(self, m);
            self.here.pop();
        }
    }

    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        let mut paths = Vec::new();
        Collector::use_paths(&u.tree, &mut Vec::new(), &mut paths);
        let public = !matches!(u.vis, syn::Visibility::Inherited);
        for (segs, visible) in paths {
            if let Some(abs) = self.absolute(&segs) {
                if public && visible != "*" {
                    self.reexports.insert(visible, abs);
                }
            }
            self.push(&segs);
        }
    }

    fn visit_path(&mut self, p: &'ast syn::Path) {
        let segs: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
        self.push(&segs);
        syn::visit::visit_path(self, p);
    }

    fn visit_macro(&mut self, m: &'ast syn::Macro) {
        self.macro_tokens(m.tokens.clone());
        syn::visit::visit_macro(self, m);
    }
}

/// An edge of the file-level graph: from module, to module, what was written where.
#[derive(Debug, Clone)]
struct Edge {
    from: ModPath,
    to: ModPath,
    text: String,
}

struct CrateGraph {
    name: String,
    modules: BTreeSet<ModPath>,
    edges: Vec<Edge>,
}

fn crate_graph(name: &str, src: &Path) -> CrateGraph {
    let files = module_files(src);
    let modules: BTreeSet<ModPath> = files.keys().cloned().collect();
    let mut collected: BTreeMap<ModPath, Collector> = BTreeMap::new();
    for (m, file) in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let ast = syn::parse_file(&text)
            .unwrap_or_else(|e| panic!("{}: not parsable: {e}", file.display()));
        let mut c = Collector {
            here: m.clone(),
            modules: modules.clone(),
            ..Collector::default()
        };
        // `mod x;` under #[cfg(test)] declares a test-only file: it is skipped below
        c.visit_file(&ast);
        collected.insert(m.clone(), c);
    }
    // test-only files (`#[cfg(test)] mod x;`)
    let mut test_only: BTreeSet<ModPath> = BTreeSet::new();
    for (m, file) in &files {
        let ast = syn::parse_file(&std::fs::read_to_string(file).unwrap()).unwrap();
        for item in &ast.items {
            if let syn::Item::Mod(md) = item {
                if md.content.is_none() && is_cfg_test(&md.attrs) {
                    let mut child = m.clone();
                    child.push(md.ident.to_string());
                    test_only.insert(child);
                }
            }
        }
    }
    let longest_module = |path: &ModPath| -> (ModPath, usize) {
        (0..=path.len())
            .rev()
            .map(|n| path[..n].to_vec())
            .find(|p| modules.contains(p))
            .map(|p| {
                let n = p.len();
                (p, n)
            })
            .unwrap_or((Vec::new(), 0))
    };
    // the module that defines what `path` names, following re-exports
    let resolve = |path: &ModPath| -> ModPath {
        let mut path = path.clone();
        for _ in 0..16 {
            let (m, n) = longest_module(&path);
            let next = path.get(n);
            match next.and_then(|name| collected.get(&m).and_then(|c| c.reexports.get(name))) {
                Some(target) if *target != path => {
                    let mut p = target.clone();
                    p.extend(path[n + 1..].iter().cloned());
                    path = p;
                }
                _ => return m,
            }
        }
        longest_module(&path).0
    };
    let mut edges = Vec::new();
    for (m, c) in &collected {
        if test_only.iter().any(|t| m.starts_with(t)) {
            continue;
        }
        for r in &c.refs {
            let to = resolve(&r.path);
            if to != *m {
                edges.push(Edge {
                    from: m.clone(),
                    to,
                    text: r.text.clone(),
                });
            }
        }
    }
    CrateGraph {
        name: name.to_string(),
        modules: modules
            .into_iter()
            .filter(|m| !test_only.iter().any(|t| m.starts_with(t)))
            .collect(),
        edges,
    }
}

/// The strongly connected components with more than one node (Tarjan 1972).
fn cycles(nodes: &[String], adj: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        adj: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<String, usize>,
        low: BTreeMap<String, usize>,
        stack: Vec<String>,
        on_stack: BTreeSet<String>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    fn strong(s: &mut State, v: &str) {
        s.index.insert(v.to_string(), s.next);
        s.low.insert(v.to_string(), s.next);
        s.next += 1;
        s.stack.push(v.to_string());
        s.on_stack.insert(v.to_string());
        for w in s.adj.get(v).into_iter().flatten() {
            if !s.index.contains_key(w) {
                strong(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if s.on_stack.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = s.stack.pop().unwrap();
                s.on_stack.remove(&w);
                let done = w == v;
                comp.push(w);
                if done {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                s.out.push(comp);
            }
        }
    }
    let mut s = State {
        adj,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in nodes {
        if !s.index.contains_key(v) {
            strong(&mut s, v);
        }
    }
    s.out
}

fn show(m: &[String]) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

/// The cycles at every directory level, each with the references that make it.
fn level_cycles(g: &CrateGraph) -> Vec<String> {
    let dirs: BTreeSet<ModPath> = g
        .modules
        .iter()
        .flat_map(|m| (0..m.len()).map(|n| m[..n].to_vec()))
        .collect();
    let mut report = Vec::new();
    for dir in &dirs {
        let child = |m: &ModPath| -> Option<String> {
            (m.len() > dir.len() && m.starts_with(dir)).then(|| m[dir.len()].clone())
        };
        let nodes: Vec<String> = g
            .modules
            .iter()
            .filter_map(&child)
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        let mut adj: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        let mut why: BTreeMap<(String, String), Vec<String>> = BTreeMap::new();
        for e in &g.edges {
            if let (Some(a), Some(b)) = (child(&e.from), child(&e.to)) {
                if a != b {
                    adj.entry(a.clone()).or_default().insert(b.clone());
                    why.entry((a, b)).or_default().push(format!(
                        "{} names `{}`",
                        show(&e.from),
                        e.text
                    ));
                }
            }
        }
        for comp in cycles(&nodes, &adj) {
            let mut text = format!(
                "{}: cycle inside `{}` between {}:",
                g.name,
                show(dir),
                comp.join(", ")
            );
            for a in &comp {
                for b in &comp {
                    if let Some(w) = why.get(&(a.clone(), b.clone())) {
                        text.push_str(&format!("\n    {a} → {b}: {}", w[0]));
                        if w.len() > 1 {
                            text.push_str(&format!(" (and {} more)", w.len() - 1));
                        }
                    }
                }
            }
            report.push(text);
        }
    }
    report
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn module_graphs_are_acyclic() {
    let mut report = Vec::new();
    for (name, dir) in [("solver", "solver/src"), ("harness", "harness/src")] {
        let g = crate_graph(name, &root().join(dir));
        assert!(
            g.modules.len() > 10 && g.edges.len() > 20,
            "{name}: found only {} modules and {} edges: the parser misses them",
            g.modules.len(),
            g.edges.len()
        );
        report.extend(level_cycles(&g));
    }
    assert!(report.is_empty(), "\n{}\n", report.join("\n"));
}

/// The checker itself on a small tree with known cycles: a sibling cycle through a nested
/// file, one through a re-export in `mod.rs`, one through a macro, and references that
/// must not count (a string, a comment, a `#[cfg(test)]` block, `mod.rs` ↔ its child).
#[test]
fn the_checker_finds_known_cycles_and_ignores_what_is_not_a_dependency() {
    let dir = std::env::temp_dir().join(format!("eulerfsi-module-graph-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let files = [
        (
            "lib.rs",
            "pub mod a; pub mod b; pub mod c; pub mod d; pub mod e;",
        ),
        ("a/mod.rs", "pub mod deep; pub use self::deep::Deep;"),
        ("a/deep.rs", "use crate::b::B; pub struct Deep;"),
        (
            "b.rs",
            "pub struct B; fn f() -> crate::a::Deep { crate::a::Deep }",
        ),
        (
            "c.rs",
            "pub fn c() { let _ = format!(\"{}\", crate::d::d()); }",
        ),
        ("d.rs", "pub fn d() -> u8 { crate::c::c(); 1 }"),
        (
            "e/mod.rs",
            "pub mod x; pub mod y; pub trait T {} pub fn make() -> Box<dyn T> { Box::new(x::X) }\n\
             // crate::c::c in a comment\n\
             const S: &str = \"crate::d::d\";\n\
             #[cfg(test)] mod tests { use crate::c::c; }",
        ),
        ("e/x.rs", "pub struct X; impl super::T for X {}"),
        ("e/y.rs", "use super::x::X;"),
    ];
    for (f, text) in files {
        let p = dir.join(f);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
    let g = crate_graph("test", &dir);
    let found = level_cycles(&g);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(found.len(), 2, "{found:#?}");
    assert!(found[0].contains("between a, b") && found[0].contains("a::deep names `crate::b::B`"));
    assert!(found[0].contains("b → a: b names `crate::a::Deep`"));
    assert!(found[1].contains("between c, d"), "{found:#?}");
    let from_e: Vec<&Edge> = g.edges.iter().filter(|e| e.from == ["e"]).collect();
    assert_eq!(from_e.len(), 1, "only `x::X` counts: {from_e:?}");
}

/// The graph itself, level by level (`cargo test -p eulerfsi-tests --test module_graph --
/// --ignored --nocapture`): what each module's siblings it uses.
#[test]
#[ignore = "prints the graph; run by hand"]
fn print_module_graphs() {
    for (name, dir) in [("solver", "solver/src"), ("harness", "harness/src")] {
        let g = crate_graph(name, &root().join(dir));
        let dirs: BTreeSet<ModPath> = g
            .modules
            .iter()
            .flat_map(|m| (0..m.len()).map(|n| m[..n].to_vec()))
            .collect();
        for d in &dirs {
            println!("{name}: inside `{}`", show(d));
            let mut adj: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
            for e in &g.edges {
                let child = |m: &ModPath| {
                    (m.len() > d.len() && m.starts_with(d)).then(|| m[d.len()].clone())
                };
                if let (Some(a), Some(b)) = (child(&e.from), child(&e.to)) {
                    if a != b {
                        adj.entry(a).or_default().insert(b);
                    }
                }
            }
            for (a, bs) in adj {
                println!(
                    "    {a} → {}",
                    bs.into_iter().collect::<Vec<_>>().join(", ")
                );
            }
        }
    }
}
