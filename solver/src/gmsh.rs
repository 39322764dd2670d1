//! Import of quadrilateral meshes from Gmsh `.msh` files: ASCII, format versions 2.2 and 4.1
//! (issue #3, "import of quadrilateral meshes from Gmsh").
//!
//! The layouts follow the Gmsh reference manual, §10 "Gmsh file formats": the section "MSH
//! file format" (version 4.1: `$MeshFormat`, `$PhysicalNames`, `$Entities`, then `$Nodes` and
//! `$Elements` in entity blocks; an element's physical groups are those of its entity), and
//! "Legacy formats" → "MSH file format version 2" (`$Nodes` as `tag x y z`, `$Elements` as
//! `tag type ntags tags… nodes…`, the first tag being the physical group, 0 for none). The
//! node order of the higher-order elements is that of "Node ordering" in the same chapter:
//! corners first, in the element's own orientation, then one node per edge 0-1, 1-2, 2-3,
//! 3-0, then the face node. (Subsections are cited by title: their numbers move between
//! manual versions.)
//!
//! What becomes of the file:
//!
//! * Quadrilaterals (types 3, 10 and 16: 4-, 9- and 8-node) are the cells. Only their four
//!   corners are used: the Q2 nodes of this code are built from the vertices, and where the
//!   boundary is curved the exact curve is attached to the boundary part afterwards, by name
//!   (`Curve` in [`crate::mesh`]), which is more accurate than the file's quadratic nodes.
//!   The midpoint nodes of 9- and 8-node quads are checked to lie near their edge, which
//!   catches a node order that is not the documented one.
//! * Cells are made counter-clockwise: Gmsh writes a surface's elements in the orientation of
//!   the surface, which is clockwise in the xy-plane whenever the surface normal points to −z.
//! * Line elements (types 1, 8, and the higher-order 26–28) that belong to a physical group
//!   give the boundary parts, one per physical group of dimension 1, in ascending tag order,
//!   named by `$PhysicalNames` or `physical_<tag>` where the group has no name. Every
//!   boundary edge must belong to exactly one such group, because a scene attaches its
//!   boundary conditions to these names; an unmarked edge is an error naming its node tags.
//! * Nodes not used by any quadrilateral are dropped; the rest are numbered by ascending
//!   node tag, so the same mesh in either format version gives the same [`QuadMesh`].
//! * Triangles are refused (this solver is Q2/P1disc on quadrilaterals only); the error
//!   suggests Gmsh's `Recombine`. Point elements (type 15) and surface physical groups are
//!   ignored.
//!
//! All boundary parts get [`Curve::Straight`].

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use crate::mesh::{signed_area, BoundaryPart, Curve, MeshError, QuadMesh};

/// Why a `.msh` file could not be turned into a [`QuadMesh`]. Every variant names the file;
/// those about a particular place in it give the (1-based) line number.
#[derive(Debug, thiserror::Error)]
pub enum GmshError {
    #[error("{file}: cannot read the file: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}:{line}: expected {expected}, found {found}")]
    Syntax {
        file: String,
        line: usize,
        expected: String,
        found: String,
    },
    #[error(
        "{file}: no {section} section; a Gmsh mesh file needs $MeshFormat, $Nodes and $Elements"
    )]
    MissingSection { file: String, section: String },
    #[error("{file}:{line}: mesh format version {version} is not supported; expected 2.2 or 4.1 (in Gmsh: Mesh.MshFileVersion = 4.1 or 2.2)")]
    UnsupportedVersion {
        file: String,
        line: usize,
        version: String,
    },
    #[error("{file}:{line}: binary .msh files are not supported; expected the ASCII format (in Gmsh: Mesh.Binary = 0)")]
    Binary { file: String, line: usize },
    #[error(
        "{file}:{line}: partitioned meshes are not supported; save the mesh without partitions"
    )]
    Partitioned { file: String, line: usize },
    #[error("{file}:{line}: element {element} is a triangle (Gmsh element type {kind}); only quadrilateral meshes are supported: recombine the triangles into quadrilaterals in Gmsh (`Recombine Surface{{…}};` in the .geo file, or Mesh.RecombineAll = 1)")]
    Triangle {
        file: String,
        line: usize,
        element: u64,
        kind: u32,
    },
    #[error("{file}:{line}: element {element} has Gmsh element type {kind}, which is not supported; expected a quadrilateral (3, 10, 16), a line (1, 8, 26-28) or a point (15) of a 2D mesh")]
    UnsupportedElement {
        file: String,
        line: usize,
        element: u64,
        kind: u32,
    },
    #[error("{file}:{line}: element {element} refers to node {node}, which is not in $Nodes")]
    UnknownNode {
        file: String,
        line: usize,
        element: u64,
        node: u64,
    },
    #[error("{file}:{line}: node {node} is defined twice")]
    DuplicateNode {
        file: String,
        line: usize,
        node: u64,
    },
    #[error(
        "{file}:{line}: element block on {kind} entity {tag}, which is not listed in $Entities"
    )]
    UnknownEntity {
        file: String,
        line: usize,
        kind: &'static str,
        tag: i64,
    },
    #[error("{file}: the mesh has no quadrilateral elements (types 3, 10 or 16)")]
    NoCells { file: String },
    #[error("{file}: node {node} has z = {z} but node {first} has z = {z0}; expected a planar 2D mesh (constant z)")]
    NotPlanar {
        file: String,
        node: u64,
        z: f64,
        first: u64,
        z0: f64,
    },
    #[error("{file}:{line}: quadrilateral element {element} (nodes {nodes:?}) is degenerate (area {area:.3e})")]
    Degenerate {
        file: String,
        line: usize,
        element: u64,
        nodes: [u64; 4],
        area: f64,
    },
    #[error("{file}:{line}: quadrilateral element {element} (nodes {nodes:?}) is not convex at node {node}; the bilinear cell map would fold there")]
    NotConvex {
        file: String,
        line: usize,
        element: u64,
        nodes: [u64; 4],
        node: u64,
    },
    #[error("{file}:{line}: node {node} of quadrilateral element {element} should be the midpoint node of the edge from node {a} to node {b} (Gmsh node order: corners, then the edges 0-1, 1-2, 2-3, 3-0) but lies far from that edge")]
    MidpointOffEdge {
        file: String,
        line: usize,
        element: u64,
        node: u64,
        a: u64,
        b: u64,
    },
    #[error(
        "{file}: the edge between nodes {a} and {b} is shared by more than two quadrilaterals"
    )]
    NonManifold { file: String, a: u64, b: u64 },
    #[error("{file}: the boundary edge between nodes {a} and {b} lies on no physical line group; expected every boundary curve in a Physical Curve (its name is what boundary conditions refer to)")]
    UnmarkedBoundary { file: String, a: u64, b: u64 },
    #[error("{file}:{line}: line element {element} of physical group \"{group}\" joins nodes {a} and {b}, which is not a boundary edge of the quadrilateral mesh; expected physical line groups on the boundary only")]
    LineNotOnBoundary {
        file: String,
        line: usize,
        element: u64,
        group: String,
        a: u64,
        b: u64,
    },
    #[error("{file}: the boundary edge between nodes {a} and {b} is in two physical groups, \"{first}\" and \"{second}\"; expected exactly one")]
    ConflictingGroups {
        file: String,
        a: u64,
        b: u64,
        first: String,
        second: String,
    },
    #[error("{file}: invalid mesh: {source}")]
    Mesh {
        file: String,
        #[source]
        source: MeshError,
    },
}

/// Reads a Gmsh `.msh` file (ASCII, version 2.2 or 4.1) as a quadrilateral mesh; see the
/// module documentation for what is taken from the file.
pub fn read_msh(path: &Path) -> Result<QuadMesh, GmshError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| GmshError::Io {
        file: name.clone(),
        source,
    })?;
    parse_msh(&text, &name)
}

/// Parses the text of a `.msh` file; `source_name` is used in error messages.
pub fn parse_msh(text: &str, source_name: &str) -> Result<QuadMesh, GmshError> {
    let file = source_name;
    let sections = split_sections(text, file)?;
    let find = |name: &str| sections.iter().find(|s| s.name == name);
    let format = find("MeshFormat").ok_or_else(|| GmshError::MissingSection {
        file: file.into(),
        section: "$MeshFormat".into(),
    })?;
    let version = parse_format(format, file)?;
    if let Some(s) = find("PartitionedEntities") {
        return Err(GmshError::Partitioned {
            file: file.into(),
            line: s.line,
        });
    }
    let names = match find("PhysicalNames") {
        Some(s) => parse_physical_names(s, file)?,
        None => HashMap::new(),
    };
    let missing = |section: &str| GmshError::MissingSection {
        file: file.into(),
        section: section.into(),
    };
    let nodes_section = find("Nodes").ok_or_else(|| missing("$Nodes"))?;
    let elements_section = find("Elements").ok_or_else(|| missing("$Elements"))?;
    let raw = match version {
        Version::V2 => {
            let nodes = parse_nodes_v2(nodes_section, file)?;
            let elements = parse_elements_v2(elements_section, &nodes, file)?;
            RawMesh { nodes, elements }
        }
        Version::V41 => {
            let curves = match find("Entities") {
                Some(s) => Some(parse_entities_v41(s, file)?),
                None => None,
            };
            let nodes = parse_nodes_v41(nodes_section, file)?;
            let elements = parse_elements_v41(elements_section, &nodes, curves.as_ref(), file)?;
            RawMesh { nodes, elements }
        }
    };
    build_mesh(raw, &names, file)
}

// ---------------------------------------------------------------------------------------
// Sections and tokens

/// One `$Name` … `$EndName` block, with its content lines (1-based line numbers).
struct Section<'a> {
    name: &'a str,
    line: usize,
    end_line: usize,
    lines: Vec<(usize, &'a str)>,
}

fn split_sections<'a>(text: &'a str, file: &str) -> Result<Vec<Section<'a>>, GmshError> {
    let mut sections = Vec::new();
    let mut current: Option<Section<'a>> = None;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        match current.as_mut() {
            None => {
                if line.is_empty() {
                    continue;
                }
                match line.strip_prefix('$') {
                    Some(name) if !name.is_empty() && !name.starts_with("End") => {
                        current = Some(Section {
                            name,
                            line: line_no,
                            end_line: line_no,
                            lines: Vec::new(),
                        })
                    }
                    _ => {
                        return Err(GmshError::Syntax {
                            file: file.into(),
                            line: line_no,
                            expected: "the start of a section (`$Name`)".into(),
                            found: quote(line),
                        })
                    }
                }
            }
            Some(s) => {
                if let Some(end) = line.strip_prefix("$End") {
                    if end == s.name {
                        s.end_line = line_no;
                        sections.push(current.take().expect("inside a section"));
                        continue;
                    }
                }
                // `$Comments` may contain anything; elsewhere a `$` line means a missing end.
                if line.starts_with('$') && s.name != "Comments" {
                    return Err(GmshError::Syntax {
                        file: file.into(),
                        line: line_no,
                        expected: format!("$End{}", s.name),
                        found: quote(line),
                    });
                }
                s.lines.push((line_no, raw));
            }
        }
    }
    if let Some(s) = current {
        return Err(GmshError::Syntax {
            file: file.into(),
            line: text.lines().count().max(1),
            expected: format!("$End{} (section opened on line {})", s.name, s.line),
            found: "the end of the file".into(),
        });
    }
    Ok(sections)
}

fn quote(s: &str) -> String {
    const MAX: usize = 60;
    if s.chars().count() > MAX {
        format!("`{}…`", s.chars().take(MAX).collect::<String>())
    } else {
        format!("`{s}`")
    }
}

/// Whitespace-separated tokens of a section, each with its line number.
struct Tokens<'a> {
    file: &'a str,
    section: &'a str,
    tokens: Vec<(usize, &'a str)>,
    pos: usize,
    end_line: usize,
}

impl<'a> Tokens<'a> {
    fn new(section: &Section<'a>, file: &'a str) -> Self {
        let tokens = section
            .lines
            .iter()
            .flat_map(|&(n, l)| l.split_whitespace().map(move |t| (n, t)))
            .collect();
        Self {
            file,
            section: section.name,
            tokens,
            pos: 0,
            end_line: section.end_line,
        }
    }

    /// Line of the next token (or of the section end).
    fn line(&self) -> usize {
        self.tokens
            .get(self.pos)
            .map_or(self.end_line, |&(line, _)| line)
    }

    fn next(&mut self, what: &str) -> Result<(usize, &'a str), GmshError> {
        match self.tokens.get(self.pos) {
            Some(&t) => {
                self.pos += 1;
                Ok(t)
            }
            None => Err(GmshError::Syntax {
                file: self.file.into(),
                line: self.end_line,
                expected: what.into(),
                found: format!("$End{}", self.section),
            }),
        }
    }

    fn parse<T: std::str::FromStr>(&mut self, what: &str) -> Result<T, GmshError> {
        let (line, tok) = self.next(what)?;
        tok.parse().map_err(|_| GmshError::Syntax {
            file: self.file.into(),
            line,
            expected: what.into(),
            found: quote(tok),
        })
    }

    fn usize(&mut self, what: &str) -> Result<usize, GmshError> {
        self.parse(what)
    }

    fn u64(&mut self, what: &str) -> Result<u64, GmshError> {
        self.parse(what)
    }

    fn i64(&mut self, what: &str) -> Result<i64, GmshError> {
        self.parse(what)
    }

    fn f64(&mut self, what: &str) -> Result<f64, GmshError> {
        self.parse(what)
    }

    /// Skips `n` tokens of which only the count matters.
    fn skip(&mut self, n: usize, what: &str) -> Result<(), GmshError> {
        for _ in 0..n {
            self.next(what)?;
        }
        Ok(())
    }

    /// Checks that the section holds nothing after what its counts announced.
    fn finish(&self) -> Result<(), GmshError> {
        match self.tokens.get(self.pos) {
            None => Ok(()),
            Some(&(line, tok)) => Err(GmshError::Syntax {
                file: self.file.into(),
                line,
                expected: format!(
                    "$End{} (the counts at the start of the section are used up)",
                    self.section
                ),
                found: quote(tok),
            }),
        }
    }
}

// ---------------------------------------------------------------------------------------
// Header, names, entities

#[derive(Debug, Clone, Copy, PartialEq)]
enum Version {
    /// 2.0, 2.1, 2.2: the legacy layout.
    V2,
    V41,
}

fn parse_format(s: &Section, file: &str) -> Result<Version, GmshError> {
    let mut t = Tokens::new(s, file);
    let (line, version) = t.next("the format version (e.g. 4.1)")?;
    let file_type: i64 = t.parse("the file type (0 for ASCII)")?;
    let _data_size: i64 = t.parse("the data size (8)")?;
    let v = match version {
        "2" | "2.0" | "2.1" | "2.2" => Version::V2,
        "4.1" => Version::V41,
        _ => {
            return Err(GmshError::UnsupportedVersion {
                file: file.into(),
                line,
                version: version.into(),
            })
        }
    };
    if file_type != 0 {
        return Err(GmshError::Binary {
            file: file.into(),
            line,
        });
    }
    Ok(v)
}

/// `(dimension, tag) → name` from `$PhysicalNames` (lines `dim tag "name"`).
fn parse_physical_names(s: &Section, file: &str) -> Result<HashMap<(u32, i64), String>, GmshError> {
    let syntax = |line: usize, expected: &str, found: &str| GmshError::Syntax {
        file: file.into(),
        line,
        expected: expected.into(),
        found: quote(found),
    };
    let mut lines = s.lines.iter().filter(|(_, l)| !l.trim().is_empty());
    let &(line, first) = lines.next().ok_or_else(|| GmshError::Syntax {
        file: file.into(),
        line: s.end_line,
        expected: "the number of physical names".into(),
        found: "$EndPhysicalNames".into(),
    })?;
    let n: usize = first
        .trim()
        .parse()
        .map_err(|_| syntax(line, "the number of physical names", first.trim()))?;
    let mut names = HashMap::new();
    for k in 0..n {
        let &(line, text) = lines.next().ok_or_else(|| GmshError::Syntax {
            file: file.into(),
            line: s.end_line,
            expected: format!("physical name {} of {n} (`dim tag \"name\"`)", k + 1),
            found: "$EndPhysicalNames".into(),
        })?;
        let expected = "`dim tag \"name\"`";
        let (open, close) = match (text.find('"'), text.rfind('"')) {
            (Some(a), Some(b)) if b > a => (a, b),
            _ => return Err(syntax(line, expected, text.trim())),
        };
        let mut head = text[..open].split_whitespace();
        let dim = head.next().and_then(|d| d.parse::<u32>().ok());
        let tag = head.next().and_then(|d| d.parse::<i64>().ok());
        match (dim, tag, head.next()) {
            (Some(dim), Some(tag), None) => {
                names.insert((dim, tag), text[open + 1..close].to_string());
            }
            _ => return Err(syntax(line, expected, text.trim())),
        }
    }
    if let Some(&(line, extra)) = lines.next() {
        return Err(syntax(
            line,
            "$EndPhysicalNames (the announced count is used up)",
            extra.trim(),
        ));
    }
    Ok(names)
}

/// Physical tags of each curve entity, from a 4.1 `$Entities` section.
fn parse_entities_v41(s: &Section, file: &str) -> Result<HashMap<i64, Vec<i64>>, GmshError> {
    let mut t = Tokens::new(s, file);
    let n_points = t.usize("the number of point entities")?;
    let n_curves = t.usize("the number of curve entities")?;
    let n_surfaces = t.usize("the number of surface entities")?;
    let n_volumes = t.usize("the number of volume entities")?;
    let physicals = |t: &mut Tokens| -> Result<Vec<i64>, GmshError> {
        let n = t.usize("the number of physical tags")?;
        (0..n).map(|_| t.i64("a physical tag")).collect()
    };
    for _ in 0..n_points {
        t.i64("a point tag")?;
        t.skip(3, "the point's x y z")?;
        physicals(&mut t)?;
    }
    let mut curves = HashMap::new();
    for dim in 1..=3 {
        let count = [n_curves, n_surfaces, n_volumes][dim - 1];
        for _ in 0..count {
            let tag = t.i64("an entity tag")?;
            t.skip(
                6,
                "the entity's bounding box (minX minY minZ maxX maxY maxZ)",
            )?;
            let phys = physicals(&mut t)?;
            let n_bounding = t.usize("the number of bounding entities")?;
            t.skip(n_bounding, "a bounding entity tag")?;
            if dim == 1 {
                curves.insert(tag, phys);
            }
        }
    }
    t.finish()?;
    Ok(curves)
}

// ---------------------------------------------------------------------------------------
// Nodes and elements

type Nodes = HashMap<u64, [f64; 3]>;

fn insert_node(
    nodes: &mut Nodes,
    tag: u64,
    p: [f64; 3],
    line: usize,
    file: &str,
) -> Result<(), GmshError> {
    if nodes.insert(tag, p).is_some() {
        return Err(GmshError::DuplicateNode {
            file: file.into(),
            line,
            node: tag,
        });
    }
    Ok(())
}

fn parse_nodes_v2(s: &Section, file: &str) -> Result<Nodes, GmshError> {
    let mut t = Tokens::new(s, file);
    let n = t.usize("the number of nodes")?;
    let mut nodes = HashMap::with_capacity(n);
    for _ in 0..n {
        let line = t.line();
        let tag = t.u64("a node tag")?;
        let p = [t.f64("x")?, t.f64("y")?, t.f64("z")?];
        insert_node(&mut nodes, tag, p, line, file)?;
    }
    t.finish()?;
    Ok(nodes)
}

fn parse_nodes_v41(s: &Section, file: &str) -> Result<Nodes, GmshError> {
    let mut t = Tokens::new(s, file);
    let n_blocks = t.usize("the number of entity blocks")?;
    let n_nodes = t.usize("the number of nodes")?;
    t.skip(2, "the minimum and maximum node tag")?;
    let mut nodes = HashMap::with_capacity(n_nodes);
    for _ in 0..n_blocks {
        let dim = t.usize("the entity dimension (0-3)")?;
        t.i64("the entity tag")?;
        let parametric = t.usize("the parametric flag (0 or 1)")?;
        let n = t.usize("the number of nodes in the block")?;
        let mut tags = Vec::with_capacity(n);
        for _ in 0..n {
            tags.push((t.line(), t.u64("a node tag")?));
        }
        for (line, tag) in tags {
            let p = [t.f64("x")?, t.f64("y")?, t.f64("z")?];
            if parametric != 0 {
                t.skip(dim, "the node's parametric coordinates")?;
            }
            insert_node(&mut nodes, tag, p, line, file)?;
        }
    }
    t.finish()?;
    if nodes.len() != n_nodes {
        return Err(GmshError::Syntax {
            file: file.into(),
            line: s.line + 1,
            expected: format!("{n_nodes} nodes, as the section header announces"),
            found: format!("{} nodes in the blocks", nodes.len()),
        });
    }
    Ok(nodes)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Point,
    Line,
    Quad,
    Triangle,
}

/// Shape and node count of a Gmsh element type (reference manual §10, "MSH file format",
/// the list of `elementType` values).
fn element_type(kind: u32) -> Option<(Kind, usize)> {
    Some(match kind {
        15 => (Kind::Point, 1),
        1 => (Kind::Line, 2),
        8 => (Kind::Line, 3),
        26 => (Kind::Line, 4),
        27 => (Kind::Line, 5),
        28 => (Kind::Line, 6),
        3 => (Kind::Quad, 4),
        10 => (Kind::Quad, 9),
        16 => (Kind::Quad, 8),
        2 => (Kind::Triangle, 3),
        9 => (Kind::Triangle, 6),
        20 => (Kind::Triangle, 9),
        21 => (Kind::Triangle, 10),
        22 => (Kind::Triangle, 12),
        23 => (Kind::Triangle, 15),
        24 => (Kind::Triangle, 15),
        25 => (Kind::Triangle, 21),
        _ => return None,
    })
}

struct QuadElement {
    tag: u64,
    line: usize,
    /// All nodes as written (corners first).
    nodes: Vec<u64>,
}

struct LineElement {
    tag: u64,
    line: usize,
    ends: [u64; 2],
    groups: Vec<i64>,
}

#[derive(Default)]
struct Elements {
    quads: Vec<QuadElement>,
    lines: Vec<LineElement>,
}

struct RawMesh {
    nodes: Nodes,
    elements: Elements,
}

/// Files one element; `groups` are its physical groups (lines only).
#[allow(clippy::too_many_arguments)]
fn add_element(
    out: &mut Elements,
    nodes: &Nodes,
    tag: u64,
    kind: u32,
    line: usize,
    element_nodes: Vec<u64>,
    groups: Vec<i64>,
    file: &str,
) -> Result<(), GmshError> {
    let (shape, _) = element_type(kind).expect("checked by the caller");
    for &n in &element_nodes {
        if !nodes.contains_key(&n) {
            return Err(GmshError::UnknownNode {
                file: file.into(),
                line,
                element: tag,
                node: n,
            });
        }
    }
    match shape {
        Kind::Point => {}
        Kind::Triangle => unreachable!("refused by the caller"),
        Kind::Line => out.lines.push(LineElement {
            tag,
            line,
            ends: [element_nodes[0], element_nodes[1]],
            groups,
        }),
        Kind::Quad => out.quads.push(QuadElement {
            tag,
            line,
            nodes: element_nodes,
        }),
    }
    Ok(())
}

fn check_type(kind: u32, tag: u64, line: usize, file: &str) -> Result<usize, GmshError> {
    match element_type(kind) {
        Some((Kind::Triangle, _)) => Err(GmshError::Triangle {
            file: file.into(),
            line,
            element: tag,
            kind,
        }),
        Some((_, n)) => Ok(n),
        None => Err(GmshError::UnsupportedElement {
            file: file.into(),
            line,
            element: tag,
            kind,
        }),
    }
}

fn parse_elements_v2(s: &Section, nodes: &Nodes, file: &str) -> Result<Elements, GmshError> {
    let mut t = Tokens::new(s, file);
    let n = t.usize("the number of elements")?;
    let mut out = Elements::default();
    for _ in 0..n {
        let line = t.line();
        let tag = t.u64("an element tag")?;
        let kind: u32 = t.parse("an element type")?;
        let n_nodes = check_type(kind, tag, line, file)?;
        let n_tags = t.usize("the number of tags")?;
        let tags: Vec<i64> = (0..n_tags)
            .map(|_| t.i64("a tag"))
            .collect::<Result<_, _>>()?;
        let element_nodes: Vec<u64> = (0..n_nodes)
            .map(|_| t.u64("a node tag"))
            .collect::<Result<_, _>>()?;
        // First tag: the physical group, 0 (or absent) when the element is in none.
        let groups = match tags.first() {
            Some(&g) if g != 0 => vec![g],
            _ => Vec::new(),
        };
        add_element(
            &mut out,
            nodes,
            tag,
            kind,
            line,
            element_nodes,
            groups,
            file,
        )?;
    }
    t.finish()?;
    Ok(out)
}

fn parse_elements_v41(
    s: &Section,
    nodes: &Nodes,
    curves: Option<&HashMap<i64, Vec<i64>>>,
    file: &str,
) -> Result<Elements, GmshError> {
    let mut t = Tokens::new(s, file);
    let n_blocks = t.usize("the number of entity blocks")?;
    let n_elements = t.usize("the number of elements")?;
    t.skip(2, "the minimum and maximum element tag")?;
    let mut out = Elements::default();
    let mut count = 0;
    for _ in 0..n_blocks {
        let block_line = t.line();
        let dim = t.usize("the entity dimension (0-3)")?;
        let entity = t.i64("the entity tag")?;
        let kind: u32 = t.parse("an element type")?;
        let n = t.usize("the number of elements in the block")?;
        let groups = if dim == 1 && element_type(kind).is_some_and(|(k, _)| k == Kind::Line) {
            let unknown = || GmshError::UnknownEntity {
                file: file.into(),
                line: block_line,
                kind: "curve",
                tag: entity,
            };
            curves
                .ok_or_else(unknown)?
                .get(&entity)
                .ok_or_else(unknown)?
                .clone()
        } else {
            Vec::new()
        };
        for _ in 0..n {
            let line = t.line();
            let tag = t.u64("an element tag")?;
            let n_nodes = check_type(kind, tag, line, file)?;
            let element_nodes: Vec<u64> = (0..n_nodes)
                .map(|_| t.u64("a node tag"))
                .collect::<Result<_, _>>()?;
            add_element(
                &mut out,
                nodes,
                tag,
                kind,
                line,
                element_nodes,
                groups.clone(),
                file,
            )?;
            count += 1;
        }
    }
    t.finish()?;
    if count != n_elements {
        return Err(GmshError::Syntax {
            file: file.into(),
            line: s.line + 1,
            expected: format!("{n_elements} elements, as the section header announces"),
            found: format!("{count} elements in the blocks"),
        });
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------
// From elements to a QuadMesh

fn build_mesh(
    raw: RawMesh,
    names: &HashMap<(u32, i64), String>,
    file: &str,
) -> Result<QuadMesh, GmshError> {
    let RawMesh { nodes, elements } = raw;
    if elements.quads.is_empty() {
        return Err(GmshError::NoCells { file: file.into() });
    }
    // Used nodes, numbered by ascending tag.
    let used: BTreeSet<u64> = elements
        .quads
        .iter()
        .flat_map(|q| q.nodes[..4].iter().copied())
        .collect();
    let index: HashMap<u64, usize> = used.iter().enumerate().map(|(i, &t)| (t, i)).collect();
    let tags: Vec<u64> = used.iter().copied().collect();
    let first = tags[0];
    let z0 = nodes[&first][2];
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for &t in &tags {
        let p = nodes[&t];
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    for &t in &tags {
        let z = nodes[&t][2];
        if (z - z0).abs() > 1e-10 * extent.max(f64::MIN_POSITIVE) {
            return Err(GmshError::NotPlanar {
                file: file.into(),
                node: t,
                z,
                first,
                z0,
            });
        }
    }
    let vertices: Vec<[f64; 2]> = tags.iter().map(|t| [nodes[t][0], nodes[t][1]]).collect();

    // Cells: counter-clockwise, non-degenerate, convex.
    let mut cells = Vec::with_capacity(elements.quads.len());
    for q in &elements.quads {
        let mut c = [0usize; 4];
        for k in 0..4 {
            c[k] = index[&q.nodes[k]];
        }
        let mut corner_tags = [q.nodes[0], q.nodes[1], q.nodes[2], q.nodes[3]];
        let area = signed_area(&c.map(|v| vertices[v]));
        if area.abs() <= 1e-12 * extent * extent {
            return Err(GmshError::Degenerate {
                file: file.into(),
                line: q.line,
                element: q.tag,
                nodes: corner_tags,
                area,
            });
        }
        if area < 0.0 {
            c.swap(1, 3);
            corner_tags.swap(1, 3);
        }
        for k in 0..4 {
            let (a, b, d) = (
                vertices[c[(k + 3) % 4]],
                vertices[c[k]],
                vertices[c[(k + 1) % 4]],
            );
            let cross = (b[0] - a[0]) * (d[1] - b[1]) - (b[1] - a[1]) * (d[0] - b[0]);
            if cross <= 0.0 {
                return Err(GmshError::NotConvex {
                    file: file.into(),
                    line: q.line,
                    element: q.tag,
                    nodes: corner_tags,
                    node: corner_tags[k],
                });
            }
        }
        // Midpoint nodes (in the file's orientation): node 4 + k on the edge k, k+1.
        if q.nodes.len() >= 8 {
            for k in 0..4 {
                let (a, b, m) = (q.nodes[k], q.nodes[(k + 1) % 4], q.nodes[4 + k]);
                let (pa, pb, pm) = (nodes[&a], nodes[&b], nodes[&m]);
                let len = ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt();
                let off = ((pm[0] - 0.5 * (pa[0] + pb[0])).powi(2)
                    + (pm[1] - 0.5 * (pa[1] + pb[1])).powi(2))
                .sqrt();
                // A node on a curved edge sits off the chord by the sagitta, well below half
                // the chord for any usable mesh; a node of another edge sits much farther.
                if off > 0.45 * len {
                    return Err(GmshError::MidpointOffEdge {
                        file: file.into(),
                        line: q.line,
                        element: q.tag,
                        node: m,
                        a,
                        b,
                    });
                }
            }
        }
        cells.push(c);
    }

    // Edges and how many cells share each.
    let key = |a: usize, b: usize| if a < b { [a, b] } else { [b, a] };
    let mut edge_cells: HashMap<[usize; 2], u32> = HashMap::new();
    for c in &cells {
        for k in 0..4 {
            let e = key(c[k], c[(k + 1) % 4]);
            let n = edge_cells.entry(e).or_insert(0);
            *n += 1;
            if *n > 2 {
                return Err(GmshError::NonManifold {
                    file: file.into(),
                    a: tags[e[0]],
                    b: tags[e[1]],
                });
            }
        }
    }

    // Boundary parts: the physical groups of the line elements, ascending by tag.
    let groups: BTreeSet<i64> = elements
        .lines
        .iter()
        .flat_map(|l| l.groups.iter().copied())
        .collect();
    let part_of: HashMap<i64, usize> = groups.iter().enumerate().map(|(i, &g)| (g, i)).collect();
    let parts: Vec<BoundaryPart> = groups
        .iter()
        .map(|&g| BoundaryPart {
            name: names
                .get(&(1, g))
                .cloned()
                .unwrap_or_else(|| format!("physical_{g}")),
            curve: Curve::Straight,
        })
        .collect();
    let mut edge_part: HashMap<[usize; 2], usize> = HashMap::new();
    for l in &elements.lines {
        for g in &l.groups {
            let part = part_of[g];
            let [a, b] = l.ends;
            let not_boundary = || GmshError::LineNotOnBoundary {
                file: file.into(),
                line: l.line,
                element: l.tag,
                group: parts[part].name.clone(),
                a,
                b,
            };
            let (ia, ib) = match (index.get(&a), index.get(&b)) {
                (Some(&ia), Some(&ib)) => (ia, ib),
                _ => return Err(not_boundary()),
            };
            let e = key(ia, ib);
            if edge_cells.get(&e) != Some(&1) {
                return Err(not_boundary());
            }
            match edge_part.get(&e) {
                Some(&p) if p != part => {
                    return Err(GmshError::ConflictingGroups {
                        file: file.into(),
                        a,
                        b,
                        first: parts[p].name.clone(),
                        second: parts[part].name.clone(),
                    })
                }
                _ => {
                    edge_part.insert(e, part);
                }
            }
        }
    }
    // Every boundary edge marked; reported in cell order so the message is reproducible.
    for c in &cells {
        for k in 0..4 {
            let (a, b) = (c[k], c[(k + 1) % 4]);
            let e = key(a, b);
            if edge_cells[&e] == 1 && !edge_part.contains_key(&e) {
                return Err(GmshError::UnmarkedBoundary {
                    file: file.into(),
                    a: tags[a],
                    b: tags[b],
                });
            }
        }
    }
    let mut boundary: Vec<([usize; 2], usize)> = edge_part.into_iter().collect();
    boundary.sort_unstable();
    QuadMesh::new(vertices, cells, parts, &boundary).map_err(|source| GmshError::Mesh {
        file: file.into(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn data(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name)
    }

    fn read(name: &str) -> Result<QuadMesh, GmshError> {
        read_msh(&data(name))
    }

    /// (name, number of boundary edges) of each part, in part order.
    fn part_edges(m: &QuadMesh) -> Vec<(String, usize)> {
        m.boundary_parts
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let n = m.edge_boundary.iter().filter(|b| **b == Some(i)).count();
                (p.name.clone(), n)
            })
            .collect()
    }

    fn named(parts: &[(&str, usize)]) -> Vec<(String, usize)> {
        parts.iter().map(|(n, k)| (n.to_string(), *k)).collect()
    }

    fn area(m: &QuadMesh) -> f64 {
        m.cells
            .iter()
            .map(|c| signed_area(&c.map(|v| m.vertices[v])))
            .sum()
    }

    #[test]
    fn square_v22_has_the_expected_counts_and_parts() {
        let m = read("square_2x2_v22.msh").unwrap();
        // Node 10 is used only by a point element and is dropped.
        assert_eq!(m.vertices.len(), 9);
        assert_eq!(m.n_cells(), 4);
        assert_eq!(m.edges.len(), 12);
        assert_eq!(
            part_edges(&m),
            named(&[("bottom", 2), ("right", 2), ("top", 2), ("left", 2)])
        );
        assert!(m.boundary_parts.iter().all(|p| p.curve == Curve::Straight));
        assert!((area(&m) - 1.0).abs() < 1e-15);
        // Vertices in ascending tag order: tag 1 is (0, 0), tag 9 the centre.
        assert_eq!(m.vertices[0], [0.0, 0.0]);
        assert_eq!(m.vertices[8], [0.5, 0.5]);
    }

    #[test]
    fn both_format_versions_give_the_same_mesh() {
        let a = read("square_2x2_v22.msh").unwrap();
        let b = read("square_2x2_v41.msh").unwrap();
        assert_eq!(a.vertices, b.vertices);
        assert_eq!(a.cells, b.cells);
        assert_eq!(a.edges, b.edges);
        assert_eq!(a.edge_boundary, b.edge_boundary);
        assert_eq!(a.boundary_parts, b.boundary_parts);
    }

    #[test]
    fn clockwise_cells_are_reoriented_and_unnamed_groups_get_a_fallback_name() {
        let m = read("square_2x2_clockwise_v41.msh").unwrap();
        let reference = read("square_2x2_v22.msh").unwrap();
        for c in &m.cells {
            assert!(signed_area(&c.map(|v| m.vertices[v])) > 0.0);
        }
        assert_eq!(m.vertices, reference.vertices);
        assert_eq!(m.cells, reference.cells);
        assert_eq!(
            part_edges(&m),
            named(&[("bottom", 2), ("right", 2), ("top", 2), ("physical_4", 2)])
        );
    }

    #[test]
    fn refinement_works_on_an_imported_mesh() {
        let m = read("square_2x2_v41.msh").unwrap().refined(2);
        assert_eq!(m.n_cells(), 64);
        assert_eq!(m.vertices.len(), 81);
        assert_eq!(
            part_edges(&m),
            named(&[("bottom", 8), ("right", 8), ("top", 8), ("left", 8)])
        );
        assert!((area(&m) - 1.0).abs() < 1e-14);
        // The refined mesh carries dofs like a built-in one.
        let d = crate::dofmap::DofMap::new(&m, &[("u", crate::dofmap::FieldKind::Q2)]);
        assert_eq!(d.n_q2_nodes, 17 * 17);
    }

    #[test]
    fn nine_node_quads_use_their_corners() {
        let m = read("quad9_v22.msh").unwrap();
        assert_eq!(m.vertices.len(), 6);
        assert_eq!(m.n_cells(), 2);
        assert_eq!(
            part_edges(&m),
            named(&[("wall", 4), ("inflow", 1), ("outflow", 1)])
        );
        assert!((area(&m) - 2.0).abs() < 1e-15);
        assert_eq!(m.refine().n_cells(), 8);
    }

    #[test]
    fn a_misplaced_midpoint_node_is_reported() {
        let text = std::fs::read_to_string(data("quad9_v22.msh")).unwrap();
        // Swap two midpoint nodes of element 1 (those of the edges 0-1 and 1-2).
        let bad = text.replace(
            "1 10 2 4 1 1 3 13 11 2 8 12 6 7",
            "1 10 2 4 1 1 3 13 11 8 2 12 6 7",
        );
        assert_ne!(bad, text, "the test file changed");
        match parse_msh(&bad, "bad.msh") {
            Err(GmshError::MidpointOffEdge {
                element: 1,
                node: 8,
                a: 1,
                b: 3,
                ..
            }) => {}
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn triangles_are_refused_with_a_hint() {
        let err = read("triangles_v22.msh").unwrap_err();
        assert!(
            matches!(
                err,
                GmshError::Triangle {
                    line: 24,
                    element: 6,
                    kind: 2,
                    ..
                }
            ),
            "{err:?}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("only quadrilateral meshes are supported"),
            "{msg}"
        );
        assert!(msg.contains("Recombine"), "{msg}");
        assert!(msg.contains("triangles_v22.msh:24"), "{msg}");
    }

    #[test]
    fn a_boundary_edge_without_a_group_is_reported_by_its_nodes() {
        let err = read("missing_boundary_v22.msh").unwrap_err();
        match &err {
            GmshError::UnmarkedBoundary { a: 3, b: 7, .. } => {}
            other => panic!("unexpected {other:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("nodes 3 and 7"), "{msg}");
        assert!(msg.contains("missing_boundary_v22.msh"), "{msg}");
    }

    #[test]
    fn syntax_and_format_errors_name_the_line_and_what_was_expected() {
        let good = std::fs::read_to_string(data("square_2x2_v22.msh")).unwrap();
        let line_of =
            |text: &str, needle: &str| text.lines().position(|l| l.trim() == needle).unwrap() + 1;
        // A node coordinate that is not a number.
        let bad = good.replacen("5 0.5 0 0", "5 0.5 zero 0", 1);
        let n = line_of(&bad, "5 0.5 zero 0");
        match parse_msh(&bad, "t.msh").unwrap_err() {
            GmshError::Syntax {
                line,
                expected,
                found,
                ..
            } => {
                assert_eq!(line, n);
                assert_eq!(expected, "y");
                assert_eq!(found, "`zero`");
            }
            e => panic!("unexpected {e:?}"),
        }
        // A missing end marker.
        let bad = good.replacen("$EndNodes", "", 1);
        let err = parse_msh(&bad, "t.msh").unwrap_err().to_string();
        assert!(err.contains("expected $EndNodes"), "{err}");
        // Binary and unsupported versions.
        let bin = good.replacen("2.2 0 8", "2.2 1 8", 1);
        assert!(matches!(
            parse_msh(&bin, "t.msh"),
            Err(GmshError::Binary { line: 2, .. })
        ));
        let v4 = good.replacen("2.2 0 8", "4 0 8", 1);
        assert!(matches!(
            parse_msh(&v4, "t.msh"),
            Err(GmshError::UnsupportedVersion { line: 2, .. })
        ));
        // An element naming a node that does not exist.
        let bad = good.replacen("13 3 2 5 1 8 9 7 4", "13 3 2 5 1 8 9 7 44", 1);
        assert!(matches!(
            parse_msh(&bad, "t.msh"),
            Err(GmshError::UnknownNode {
                element: 13,
                node: 44,
                ..
            })
        ));
        // Fewer elements than announced.
        let bad = good.replacen("$Elements\n13", "$Elements\n14", 1);
        let err = parse_msh(&bad, "t.msh").unwrap_err().to_string();
        assert!(
            err.contains("expected an element tag, found $EndElements"),
            "{err}"
        );
        // No file at all.
        let err = read_msh(Path::new("/nonexistent/x.msh")).unwrap_err();
        assert!(matches!(err, GmshError::Io { .. }));
        assert!(err.to_string().starts_with("/nonexistent/x.msh:"));
    }

    #[test]
    fn interior_lines_and_conflicting_groups_are_reported() {
        let good = std::fs::read_to_string(data("square_2x2_v22.msh")).unwrap();
        // A physical line on the interior edge 5-9.
        let bad = good.replacen("$Elements\n13", "$Elements\n14", 1).replacen(
            "$EndElements",
            "14 1 2 1 1 5 9\n$EndElements",
            1,
        );
        assert!(matches!(
            parse_msh(&bad, "t.msh"),
            Err(GmshError::LineNotOnBoundary {
                element: 14,
                a: 5,
                b: 9,
                ..
            })
        ));
        // The bottom edge 1-5 also in group "right".
        let bad = good.replacen("$Elements\n13", "$Elements\n14", 1).replacen(
            "$EndElements",
            "14 1 2 2 2 1 5\n$EndElements",
            1,
        );
        match parse_msh(&bad, "t.msh").unwrap_err() {
            GmshError::ConflictingGroups { first, second, .. } => {
                assert_eq!((first.as_str(), second.as_str()), ("bottom", "right"));
            }
            e => panic!("unexpected {e:?}"),
        }
    }
}
