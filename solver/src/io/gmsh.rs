//! Import of quadrilateral meshes from Gmsh `.msh` files: format versions 2.2 and 4.1,
//! ASCII and binary.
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
//! Binary files (file type 1 in `$MeshFormat`) are read as the manual describes them: the
//! header line is followed by the integer 1 written in binary, which gives the byte order;
//! `$Entities`, `$Nodes` and `$Elements` hold their fields in binary, each of the width the
//! 4.1 layout names (`int` 4 bytes, `size_t` the header's data-size, `double` 8); in 2.2 the
//! counts stay ASCII lines, node and element fields are 4-byte `int`s and the elements come
//! in blocks after a header (type, count, number of tags). Other sections stay text. The
//! reader is hand-written rather than taken from a crate because the one Rust crate for the
//! format (mshio) reads 4.1 only, and because every error here names the file and the line
//! (ASCII) or byte (binary) where it arises.
//!
//! Counts in the file are not trusted: before anything is allocated from a count, it is
//! checked against what the rest of the section (ASCII: its values; binary: the bytes left
//! in the file) can hold, so that a corrupt count is a syntax error, not an allocation of
//! terabytes.
//!
//! What becomes of the file:
//!
//! * Quadrilaterals (types 3, 10 and 16: 4-, 9- and 8-node) are the cells. Their corners
//!   are the vertices. The edge and face nodes of second-order quads are the cells' own
//!   geometry nodes ([`crate::fem::mesh::GeometryNodes`]): each cell is the isoparametric Q2 cell
//!   of its 9 nodes (for the 8-node quad, whose serendipity map lies in Q2, the centre node
//!   is the serendipity map's centre), and refinement keeps new nodes on the quadratic
//!   curves they define. Second-order boundary lines (type 8) give the edge node of their
//!   edge where the quads have none (and must agree with the quads' where both do). The
//!   midpoint nodes are checked to lie near their edge, which catches a node order that is
//!   not the documented one, and the Q2 map is checked not to fold. Where the exact curve
//!   of a boundary part is known it can be attached afterwards, by name
//!   ([`QuadMesh::attach_curve`]); it then replaces the file's quadratic on that part.
//! * Cells are made counter-clockwise: Gmsh writes a surface's elements in the orientation of
//!   the surface, which is clockwise in the xy-plane whenever the surface normal points to −z.
//! * Line elements (types 1, 8, and the higher-order 26–28, of which only the end nodes are
//!   used) that belong to a physical group give the boundary parts, one per physical group
//!   of dimension 1, in ascending tag order, named by `$PhysicalNames` or `physical_<tag>`
//!   where the group has no name. Every boundary edge must belong to exactly one such group,
//!   because a scene attaches its boundary conditions to these names; an unmarked edge is an
//!   error naming its node tags.
//! * Nodes not used as a corner of any quadrilateral are not vertices; the vertices are
//!   numbered by ascending node tag, so the same mesh in either format version (and either
//!   encoding) gives the same [`QuadMesh`].
//! * Triangles are refused (this solver is Q2/P1disc on quadrilaterals only); the error
//!   suggests Gmsh's `Recombine`. Point elements (type 15) and surface physical groups are
//!   ignored.
//!
//! All boundary parts get [`Curve::Straight`].

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use crate::fem::mesh::{signed_area, BoundaryPart, Curve, GeometryNodes, MeshError, QuadMesh};

/// Where in a `.msh` file something is: a 1-based line (ASCII, and the text sections of a
/// binary file) or a 0-based byte offset (the binary data of a binary file). Displayed
/// after the file name: `mesh.msh:12`, `mesh.msh (byte 1234)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    Line(usize),
    Byte(usize),
}

impl std::fmt::Display for Place {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Place::Line(n) => write!(f, ":{n}"),
            Place::Byte(b) => write!(f, " (byte {b})"),
        }
    }
}

/// Why a `.msh` file could not be turned into a [`QuadMesh`]. Every variant names the file;
/// those about a particular place in it give the line (or, in binary data, the byte).
#[derive(Debug, thiserror::Error)]
pub enum GmshError {
    #[error("{file}: cannot read the file: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}{at}: expected {expected}, found {found}")]
    Syntax {
        file: String,
        at: Place,
        expected: String,
        found: String,
    },
    #[error(
        "{file}: no {section} section; a Gmsh mesh file needs $MeshFormat, $Nodes and $Elements"
    )]
    MissingSection { file: String, section: String },
    #[error("{file}{at}: mesh format version {version} is not supported; expected 2.2 or 4.1 (in Gmsh: Mesh.MshFileVersion = 4.1 or 2.2)")]
    UnsupportedVersion {
        file: String,
        at: Place,
        version: String,
    },
    #[error("{file}{at}: partitioned meshes are not supported; save the mesh without partitions")]
    Partitioned { file: String, at: Place },
    #[error("{file}{at}: element {element} is a triangle (Gmsh element type {kind}); only quadrilateral meshes are supported: recombine the triangles into quadrilaterals in Gmsh (`Recombine Surface{{…}};` in the .geo file, or Mesh.RecombineAll = 1)")]
    Triangle {
        file: String,
        at: Place,
        element: u64,
        kind: i64,
    },
    #[error("{file}{at}: element {element} has Gmsh element type {kind}, which is not supported; expected a quadrilateral (3, 10, 16), a line (1, 8, 26-28) or a point (15) of a 2D mesh")]
    UnsupportedElement {
        file: String,
        at: Place,
        element: u64,
        kind: i64,
    },
    #[error("{file}{at}: element {element} refers to node {node}, which is not in $Nodes")]
    UnknownNode {
        file: String,
        at: Place,
        element: u64,
        node: u64,
    },
    #[error("{file}{at}: node {node} is defined twice")]
    DuplicateNode { file: String, at: Place, node: u64 },
    #[error("{file}{at}: element block on {kind} entity {tag}, which is not listed in $Entities")]
    UnknownEntity {
        file: String,
        at: Place,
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
    #[error("{file}{at}: quadrilateral element {element} (nodes {nodes:?}) is degenerate (area {area:.3e})")]
    Degenerate {
        file: String,
        at: Place,
        element: u64,
        nodes: [u64; 4],
        area: f64,
    },
    #[error("{file}{at}: quadrilateral element {element} (nodes {nodes:?}) is not convex at node {node}; the bilinear cell map would fold there")]
    NotConvex {
        file: String,
        at: Place,
        element: u64,
        nodes: [u64; 4],
        node: u64,
    },
    #[error("{file}{at}: node {node} of quadrilateral element {element} should be the midpoint node of the edge from node {a} to node {b} (Gmsh node order: corners, then the edges 0-1, 1-2, 2-3, 3-0) but lies far from that edge")]
    MidpointOffEdge {
        file: String,
        at: Place,
        element: u64,
        node: u64,
        a: u64,
        b: u64,
    },
    #[error("{file}{at}: the second-order quadrilateral element {element} is folded by its edge and centre nodes (its Q2 map has det J = {det:.3e} ≤ 0 inside); expected edge nodes between the corners of their edge and a centre node inside the cell")]
    Folded {
        file: String,
        at: Place,
        element: u64,
        det: f64,
    },
    #[error("{file}{at}: element {element} gives node {second} as the edge node between nodes {a} and {b}, but another element gives node {first}; expected one node per edge (a conforming second-order mesh)")]
    EdgeNodeMismatch {
        file: String,
        at: Place,
        element: u64,
        a: u64,
        b: u64,
        first: u64,
        second: u64,
    },
    #[error(
        "{file}: the edge between nodes {a} and {b} is shared by more than two quadrilaterals"
    )]
    NonManifold { file: String, a: u64, b: u64 },
    #[error("{file}: the boundary edge between nodes {a} and {b} lies on no physical line group; expected every boundary curve in a Physical Curve (its name is what boundary conditions refer to)")]
    UnmarkedBoundary { file: String, a: u64, b: u64 },
    #[error("{file}{at}: line element {element} of physical group \"{group}\" joins nodes {a} and {b}, which is not a boundary edge of the quadrilateral mesh; expected physical line groups on the boundary only")]
    LineNotOnBoundary {
        file: String,
        at: Place,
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

/// Reads a Gmsh `.msh` file (version 2.2 or 4.1, ASCII or binary) as a quadrilateral mesh;
/// see the module documentation for what is taken from the file.
pub fn read_msh(path: &Path) -> Result<QuadMesh, GmshError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| GmshError::Io {
        file: name.clone(),
        source,
    })?;
    parse_msh_bytes(&bytes, &name)
}

/// Parses the text of an ASCII `.msh` file; `source_name` is used in error messages.
pub fn parse_msh(text: &str, source_name: &str) -> Result<QuadMesh, GmshError> {
    parse_msh_bytes(text.as_bytes(), source_name)
}

/// Parses the bytes of a `.msh` file, ASCII or binary; `source_name` is used in error
/// messages.
pub fn parse_msh_bytes(bytes: &[u8], source_name: &str) -> Result<QuadMesh, GmshError> {
    let file = source_name;
    let format = read_format(bytes, file)?;
    let (raw, names) = if format.binary {
        parse_binary(bytes, &format, file)?
    } else {
        // Text outside UTF-8 (a Latin-1 comment or name) is replaced, not refused: only the
        // numbers matter, and the line numbers stay those of the file.
        parse_ascii(&String::from_utf8_lossy(bytes), format.version, file)?
    };
    build_mesh(raw, &names, file)
}

// ---------------------------------------------------------------------------------------
// The header

#[derive(Debug, Clone, Copy, PartialEq)]
enum Version {
    /// 2.0, 2.1, 2.2: the legacy layout.
    V2,
    V41,
}

struct Format {
    version: Version,
    binary: bool,
    /// The header's data-size: sizeof(double) in 2.2, sizeof(size_t) in 4.1.
    data_size: usize,
}

/// The `$MeshFormat` header line: `version file-type data-size`.
fn read_format(bytes: &[u8], file: &str) -> Result<Format, GmshError> {
    let mut lines = bytes.split(|&b| b == b'\n').enumerate();
    let header = loop {
        match lines.next() {
            None => {
                return Err(GmshError::MissingSection {
                    file: file.into(),
                    section: "$MeshFormat".into(),
                })
            }
            Some((i, l)) if l.trim_ascii() == b"$MeshFormat" => {
                // a file that ends after `$MeshFormat`: an empty header on the next line
                break lines.next().unwrap_or((i + 1, b""));
            }
            Some(_) => {}
        }
    };
    let (i, line) = header;
    let at = Place::Line(i + 1);
    let text = String::from_utf8_lossy(line);
    let mut tokens = text.split_whitespace();
    let syntax = |expected: &str, found: Option<&str>| GmshError::Syntax {
        file: file.into(),
        at,
        expected: expected.into(),
        found: found.map_or_else(|| "the end of the line".into(), quote),
    };
    let version = tokens.next();
    let file_type = tokens.next();
    let data_size = tokens.next();
    let version = match version {
        Some("2" | "2.0" | "2.1" | "2.2") => Version::V2,
        Some("4.1") => Version::V41,
        Some(v) => {
            return Err(GmshError::UnsupportedVersion {
                file: file.into(),
                at,
                version: v.into(),
            })
        }
        None => return Err(syntax("the format version (e.g. 4.1)", None)),
    };
    let binary = match file_type {
        Some("0") => false,
        Some("1") => true,
        other => return Err(syntax("the file type (0 for ASCII, 1 for binary)", other)),
    };
    let data_size = match (version, data_size.map(str::parse::<usize>)) {
        (Version::V2, Some(Ok(8))) => 8,
        (Version::V41, Some(Ok(n @ (4 | 8)))) => n,
        (Version::V2, _) => return Err(syntax("the data size 8 (sizeof(double))", data_size)),
        (Version::V41, _) => {
            return Err(syntax("the data size 8 or 4 (sizeof(size_t))", data_size))
        }
    };
    Ok(Format {
        version,
        binary,
        data_size,
    })
}

// ---------------------------------------------------------------------------------------
// ASCII files: sections and tokens

type Names = HashMap<(u32, i64), String>;

fn parse_ascii(text: &str, version: Version, file: &str) -> Result<(RawMesh, Names), GmshError> {
    let sections = split_sections(text, file)?;
    let find = |name: &str| sections.iter().find(|s| s.name == name);
    if let Some(s) = find("PartitionedEntities") {
        return Err(GmshError::Partitioned {
            file: file.into(),
            at: Place::Line(s.line),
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
            let nodes = with_tokens(nodes_section, file, parse_nodes_v2)?;
            let mut t = Tokens::new(elements_section, file);
            let elements = parse_elements_v2_ascii(&mut t, &nodes)?;
            t.finish()?;
            RawMesh { nodes, elements }
        }
        Version::V41 => {
            let curves = match find("Entities") {
                Some(s) => Some(with_tokens(s, file, parse_entities_v41)?),
                None => None,
            };
            let nodes = with_tokens(nodes_section, file, parse_nodes_v41)?;
            let mut t = Tokens::new(elements_section, file);
            let elements = parse_elements_v41(&mut t, &nodes, curves.as_ref())?;
            t.finish()?;
            RawMesh { nodes, elements }
        }
    };
    Ok((raw, names))
}

/// Runs a section parser on the tokens of an ASCII section and checks that it used them up.
fn with_tokens<'a, T>(
    section: &Section<'a>,
    file: &'a str,
    parse: impl FnOnce(&mut Tokens<'a>) -> Result<T, GmshError>,
) -> Result<T, GmshError> {
    let mut t = Tokens::new(section, file);
    let out = parse(&mut t)?;
    t.finish()?;
    Ok(out)
}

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
                            at: Place::Line(line_no),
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
                        at: Place::Line(line_no),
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
            at: Place::Line(text.lines().count().max(1)),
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

/// The minimum size of one item that a count announces, in fields of each kind: what the
/// count is checked against before anything is allocated from it.
#[derive(Debug, Clone, Copy)]
struct Layout {
    ints: u64,
    sizes: u64,
    reals: u64,
}

const fn layout(ints: u64, sizes: u64, reals: u64) -> Layout {
    Layout { ints, sizes, reals }
}

/// The fields of a section, whether ASCII tokens or binary data: each section parser is
/// written once, naming each field's type as the 4.1 layout does (`int`, `size_t`,
/// `double`).
trait Fields {
    fn file(&self) -> &str;
    /// Where the next field starts.
    fn place(&self) -> Place;
    /// An `int` (binary: 4 bytes, signed).
    fn int(&mut self, what: &str) -> Result<i64, GmshError>;
    /// A `size_t` (binary: data-size bytes, unsigned).
    fn size(&mut self, what: &str) -> Result<u64, GmshError>;
    /// A `double` (binary: 8 bytes).
    fn real(&mut self, what: &str) -> Result<f64, GmshError>;
    /// The count that opens a version-2 `$Nodes` or `$Elements` section, which is an ASCII
    /// line in binary files too.
    fn count_line(&mut self, what: &str) -> Result<u64, GmshError>;
    /// How many items of `layout` the rest of the section (or file) can hold at most, and
    /// the unit that is counted ("values", "bytes").
    fn room(&self, layout: Layout) -> (u64, &'static str);

    /// `count` (read at `at`) as a usize, if the rest of the input can hold that many items
    /// of at least `layout`: the guard before any allocation from a count.
    fn fits(&self, count: u64, at: Place, layout: Layout, what: &str) -> Result<usize, GmshError> {
        let (room, unit) = self.room(layout);
        match usize::try_from(count) {
            Ok(n) if count <= room => Ok(n),
            _ => Err(GmshError::Syntax {
                file: self.file().into(),
                at,
                expected: format!(
                    "a number of {what} that the rest of the file can hold (at most {room}, \
                     counting the {unit} each needs)"
                ),
                found: format!("`{count}`"),
            }),
        }
    }

    /// A count read with `read` and checked by `fits`.
    fn count(
        &mut self,
        what: &str,
        items: &str,
        layout: Layout,
        read: fn(&mut Self, &str) -> Result<u64, GmshError>,
    ) -> Result<usize, GmshError>
    where
        Self: Sized,
    {
        let at = self.place();
        let n = read(self, what)?;
        self.fits(n, at, layout, items)
    }

    /// An `int` count (as in the binary 2.2 element headers), checked by `fits`.
    fn int_count(&mut self, what: &str, items: &str, layout: Layout) -> Result<usize, GmshError>
    where
        Self: Sized,
    {
        let at = self.place();
        let n = self.int(what)?;
        let n = u64::try_from(n).map_err(|_| GmshError::Syntax {
            file: self.file().into(),
            at,
            expected: what.into(),
            found: format!("`{n}`"),
        })?;
        self.fits(n, at, layout, items)
    }

    /// A node tag, which Gmsh numbers from 1.
    fn node_tag(&mut self, read_size: bool) -> Result<(Place, u64), GmshError> {
        let at = self.place();
        let what = "a node tag (≥ 1)";
        let tag = if read_size {
            self.size(what)?
        } else {
            let t = self.int(what)?;
            u64::try_from(t).unwrap_or(0)
        };
        if tag == 0 {
            return Err(GmshError::Syntax {
                file: self.file().into(),
                at,
                expected: what.into(),
                found: "`0` or a negative tag".into(),
            });
        }
        Ok((at, tag))
    }

    /// A finite coordinate.
    fn coordinate(&mut self, what: &str) -> Result<f64, GmshError> {
        let at = self.place();
        let x = self.real(what)?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(GmshError::Syntax {
                file: self.file().into(),
                at,
                expected: format!("a finite {what}"),
                found: format!("{x}"),
            })
        }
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

    fn next(&mut self, what: &str) -> Result<(usize, &'a str), GmshError> {
        match self.tokens.get(self.pos) {
            Some(&t) => {
                self.pos += 1;
                Ok(t)
            }
            None => Err(GmshError::Syntax {
                file: self.file.into(),
                at: Place::Line(self.end_line),
                expected: what.into(),
                found: format!("$End{}", self.section),
            }),
        }
    }

    fn parse<T: std::str::FromStr>(&mut self, what: &str) -> Result<T, GmshError> {
        let (line, tok) = self.next(what)?;
        tok.parse().map_err(|_| GmshError::Syntax {
            file: self.file.into(),
            at: Place::Line(line),
            expected: what.into(),
            found: quote(tok),
        })
    }

    /// Checks that the section holds nothing after what its counts announced.
    fn finish(&self) -> Result<(), GmshError> {
        match self.tokens.get(self.pos) {
            None => Ok(()),
            Some(&(line, tok)) => Err(GmshError::Syntax {
                file: self.file.into(),
                at: Place::Line(line),
                expected: format!(
                    "$End{} (the counts at the start of the section are used up)",
                    self.section
                ),
                found: quote(tok),
            }),
        }
    }
}

impl Fields for Tokens<'_> {
    fn file(&self) -> &str {
        self.file
    }
    fn place(&self) -> Place {
        Place::Line(
            self.tokens
                .get(self.pos)
                .map_or(self.end_line, |&(line, _)| line),
        )
    }
    fn int(&mut self, what: &str) -> Result<i64, GmshError> {
        self.parse(what)
    }
    fn size(&mut self, what: &str) -> Result<u64, GmshError> {
        self.parse(what)
    }
    fn real(&mut self, what: &str) -> Result<f64, GmshError> {
        self.parse(what)
    }
    fn count_line(&mut self, what: &str) -> Result<u64, GmshError> {
        self.parse(what)
    }
    fn room(&self, l: Layout) -> (u64, &'static str) {
        let left = (self.tokens.len() - self.pos) as u64;
        (left / (l.ints + l.sizes + l.reals).max(1), "values")
    }
}

// ---------------------------------------------------------------------------------------
// Binary files

/// A cursor over the bytes of a binary `.msh` file.
struct Binary<'a> {
    file: &'a str,
    bytes: &'a [u8],
    pos: usize,
    /// The file was written with the other byte order than this machine's little-endian
    /// reading assumes (the `$MeshFormat` integer 1 reads as 2^24).
    big_endian: bool,
    size_width: usize,
}

impl<'a> Binary<'a> {
    fn end_error(&self, what: &str) -> GmshError {
        GmshError::Syntax {
            file: self.file.into(),
            at: Place::Byte(self.pos),
            expected: what.into(),
            found: "the end of the file".into(),
        }
    }

    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], GmshError> {
        let bytes: [u8; N] = self
            .bytes
            .get(self.pos..self.pos + N)
            .and_then(|b| b.try_into().ok())
            .ok_or_else(|| self.end_error(what))?;
        self.pos += N;
        Ok(if self.big_endian {
            let mut b = bytes;
            b.reverse();
            b
        } else {
            bytes
        })
    }

    fn at_end(&self) -> bool {
        self.pos >= self.bytes.len()
    }

    fn skip_whitespace(&mut self) {
        while self
            .bytes
            .get(self.pos)
            .is_some_and(u8::is_ascii_whitespace)
        {
            self.pos += 1;
        }
    }

    /// 1-based line number of a byte offset, for the text parts of a binary file.
    fn line_of(&self, offset: usize) -> usize {
        1 + self.bytes[..offset.min(self.bytes.len())]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
    }

    /// The next line (without its end), and the offset where it starts.
    fn line(&mut self, what: &str) -> Result<(usize, &'a str), GmshError> {
        if self.at_end() {
            return Err(self.end_error(what));
        }
        let start = self.pos;
        let end = self.bytes[start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(self.bytes.len(), |i| start + i);
        self.pos = (end + 1).min(self.bytes.len());
        let text = std::str::from_utf8(&self.bytes[start..end]).map_err(|_| GmshError::Syntax {
            file: self.file.into(),
            at: Place::Byte(start),
            expected: what.into(),
            found: "bytes that are not text".into(),
        })?;
        Ok((start, text.trim()))
    }

    /// Skips whitespace, then expects the line `$End<name>`.
    fn expect_end(&mut self, name: &str) -> Result<(), GmshError> {
        self.skip_whitespace();
        let start = self.pos;
        let expected = format!("$End{name} (the counts at the start of the section are used up)");
        let found = self.bytes[start..]
            .iter()
            .take_while(|&&b| b != b'\n')
            .take(40)
            .copied()
            .collect::<Vec<u8>>();
        let end = format!("$End{name}");
        match self.line(&expected) {
            Ok((_, line)) if line == end => Ok(()),
            Ok(_) | Err(_) if start < self.bytes.len() => Err(GmshError::Syntax {
                file: self.file.into(),
                at: Place::Byte(start),
                expected,
                found: format!("`{}`", String::from_utf8_lossy(&found).escape_debug()),
            }),
            _ => Err(GmshError::Syntax {
                file: self.file.into(),
                at: Place::Byte(start),
                expected,
                found: "the end of the file".into(),
            }),
        }
    }
}

impl Fields for Binary<'_> {
    fn file(&self) -> &str {
        self.file
    }
    fn place(&self) -> Place {
        Place::Byte(self.pos)
    }
    fn int(&mut self, what: &str) -> Result<i64, GmshError> {
        Ok(i32::from_le_bytes(self.take::<4>(what)?) as i64)
    }
    fn size(&mut self, what: &str) -> Result<u64, GmshError> {
        Ok(match self.size_width {
            4 => u32::from_le_bytes(self.take::<4>(what)?) as u64,
            _ => u64::from_le_bytes(self.take::<8>(what)?),
        })
    }
    fn real(&mut self, what: &str) -> Result<f64, GmshError> {
        Ok(f64::from_le_bytes(self.take::<8>(what)?))
    }
    fn count_line(&mut self, what: &str) -> Result<u64, GmshError> {
        let (start, line) = self.line(what)?;
        line.parse().map_err(|_| GmshError::Syntax {
            file: self.file.into(),
            at: Place::Line(self.line_of(start)),
            expected: what.into(),
            found: quote(line),
        })
    }
    fn room(&self, l: Layout) -> (u64, &'static str) {
        let left = self.bytes.len().saturating_sub(self.pos) as u64;
        let per_item = 4 * l.ints + self.size_width as u64 * l.sizes + 8 * l.reals;
        (left / per_item.max(1), "bytes")
    }
}

fn parse_binary(bytes: &[u8], format: &Format, file: &str) -> Result<(RawMesh, Names), GmshError> {
    let mut r = Binary {
        file,
        bytes,
        pos: 0,
        big_endian: false,
        size_width: match format.version {
            Version::V41 => format.data_size,
            // version 2 has no size_t fields
            Version::V2 => 4,
        },
    };
    let mut names = HashMap::new();
    let mut nodes: Option<Nodes> = None;
    let mut curves: Option<HashMap<i64, Vec<i64>>> = None;
    let mut elements: Option<Elements> = None;
    loop {
        r.skip_whitespace();
        if r.at_end() {
            break;
        }
        let (start, header) = r.line("the start of a section (`$Name`)")?;
        let name = match header.strip_prefix('$') {
            Some(name) if !name.is_empty() && !name.starts_with("End") => name,
            _ => {
                return Err(GmshError::Syntax {
                    file: file.into(),
                    at: Place::Byte(start),
                    expected: "the start of a section (`$Name`)".into(),
                    found: quote(header),
                })
            }
        };
        let binary_section = match name {
            "MeshFormat" => {
                r.line("the format line")?;
                let at = r.pos;
                let one = r.take::<4>("the integer 1 in binary (the byte order)")?;
                r.big_endian = match u32::from_le_bytes(one) {
                    1 => false,
                    0x0100_0000 => true,
                    _ => {
                        return Err(GmshError::Syntax {
                            file: file.into(),
                            at: Place::Byte(at),
                            expected: "the integer 1 in binary (the byte order)".into(),
                            found: format!("the bytes {one:02x?}"),
                        })
                    }
                };
                true
            }
            "Entities" if format.version == Version::V41 => {
                curves = Some(parse_entities_v41(&mut r)?);
                true
            }
            "Nodes" => {
                nodes = Some(match format.version {
                    Version::V2 => parse_nodes_v2(&mut r)?,
                    Version::V41 => parse_nodes_v41(&mut r)?,
                });
                true
            }
            "Elements" => {
                let Some(nodes) = &nodes else {
                    return Err(GmshError::Syntax {
                        file: file.into(),
                        at: Place::Byte(start),
                        expected: "$Nodes before $Elements".into(),
                        found: "$Elements".into(),
                    });
                };
                elements = Some(match format.version {
                    Version::V2 => parse_elements_v2_binary(&mut r, nodes)?,
                    Version::V41 => parse_elements_v41(&mut r, nodes, curves.as_ref())?,
                });
                true
            }
            "PartitionedEntities" => {
                return Err(GmshError::Partitioned {
                    file: file.into(),
                    at: Place::Line(r.line_of(start)),
                })
            }
            _ => false,
        };
        if binary_section {
            r.expect_end(name)?;
            continue;
        }
        // A text section: its lines up to `$End<name>`.
        let line0 = r.line_of(start) + 1;
        let end = format!("$End{name}");
        let mut lines = Vec::new();
        loop {
            if r.at_end() {
                return Err(GmshError::Syntax {
                    file: file.into(),
                    at: Place::Byte(r.pos),
                    expected: format!("{end} (section opened on line {})", line0 - 1),
                    found: "the end of the file".into(),
                });
            }
            let from = r.pos;
            let stop = r.bytes[from..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(r.bytes.len(), |i| from + i);
            r.pos = (stop + 1).min(r.bytes.len());
            let text = String::from_utf8_lossy(&r.bytes[from..stop]).into_owned();
            if text.trim() == end {
                break;
            }
            lines.push(text);
        }
        if name == "PhysicalNames" {
            let section = Section {
                name,
                line: line0 - 1,
                end_line: line0 + lines.len(),
                lines: lines
                    .iter()
                    .enumerate()
                    .map(|(i, l)| (line0 + i, l.as_str()))
                    .collect(),
            };
            names = parse_physical_names(&section, file)?;
        }
    }
    let missing = |section: &str| GmshError::MissingSection {
        file: file.into(),
        section: section.into(),
    };
    let nodes = nodes.ok_or_else(|| missing("$Nodes"))?;
    let elements = elements.ok_or_else(|| missing("$Elements"))?;
    Ok((RawMesh { nodes, elements }, names))
}

// ---------------------------------------------------------------------------------------
// Names and entities

/// `(dimension, tag) → name` from `$PhysicalNames` (lines `dim tag "name"`).
fn parse_physical_names(s: &Section, file: &str) -> Result<Names, GmshError> {
    let syntax = |line: usize, expected: &str, found: &str| GmshError::Syntax {
        file: file.into(),
        at: Place::Line(line),
        expected: expected.into(),
        found: quote(found),
    };
    let mut lines = s.lines.iter().filter(|(_, l)| !l.trim().is_empty());
    let &(line, first) = lines.next().ok_or_else(|| GmshError::Syntax {
        file: file.into(),
        at: Place::Line(s.end_line),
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
            at: Place::Line(s.end_line),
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
fn parse_entities_v41<F: Fields>(t: &mut F) -> Result<HashMap<i64, Vec<i64>>, GmshError> {
    // a point: tag, x y z, the number of physical tags; a curve, surface or volume: tag,
    // bounding box, the numbers of physical tags and of bounding entities
    let point = layout(1, 1, 3);
    let entity = layout(1, 2, 6);
    let n_points = t.count("the number of point entities", "points", point, F::size)?;
    let n_curves = t.count("the number of curve entities", "curves", entity, F::size)?;
    let n_surfaces = t.count(
        "the number of surface entities",
        "surfaces",
        entity,
        F::size,
    )?;
    let n_volumes = t.count("the number of volume entities", "volumes", entity, F::size)?;
    let tags = |t: &mut F, what: &str, items: &str| -> Result<Vec<i64>, GmshError> {
        let n = t.count(what, items, layout(1, 0, 0), F::size)?;
        let mut v = Vec::with_capacity(n);
        for _ in 0..n {
            v.push(t.int("an entity tag")?);
        }
        Ok(v)
    };
    for _ in 0..n_points {
        t.int("a point tag")?;
        for what in ["the point's x", "the point's y", "the point's z"] {
            t.real(what)?;
        }
        tags(t, "the number of physical tags", "physical tags")?;
    }
    let mut curves = HashMap::with_capacity(n_curves);
    for dim in 1..=3 {
        let count = [n_curves, n_surfaces, n_volumes][dim - 1];
        for _ in 0..count {
            let tag = t.int("an entity tag")?;
            for _ in 0..6 {
                t.real("the entity's bounding box (minX minY minZ maxX maxY maxZ)")?;
            }
            let phys = tags(t, "the number of physical tags", "physical tags")?;
            tags(t, "the number of bounding entities", "bounding entities")?;
            if dim == 1 {
                curves.insert(tag, phys);
            }
        }
    }
    Ok(curves)
}

// ---------------------------------------------------------------------------------------
// Nodes and elements

type Nodes = HashMap<u64, [f64; 3]>;

fn insert_node(
    nodes: &mut Nodes,
    tag: u64,
    p: [f64; 3],
    at: Place,
    file: &str,
) -> Result<(), GmshError> {
    if nodes.insert(tag, p).is_some() {
        return Err(GmshError::DuplicateNode {
            file: file.into(),
            at,
            node: tag,
        });
    }
    Ok(())
}

fn parse_nodes_v2<F: Fields>(t: &mut F) -> Result<Nodes, GmshError> {
    let n = t.count(
        "the number of nodes",
        "nodes",
        layout(1, 0, 3),
        F::count_line,
    )?;
    let mut nodes = HashMap::with_capacity(n);
    for _ in 0..n {
        let (at, tag) = t.node_tag(false)?;
        let p = [t.coordinate("x")?, t.coordinate("y")?, t.coordinate("z")?];
        insert_node(&mut nodes, tag, p, at, t.file())?;
    }
    Ok(nodes)
}

fn parse_nodes_v41<F: Fields>(t: &mut F) -> Result<Nodes, GmshError> {
    let node = layout(0, 1, 3);
    let n_blocks = t.count(
        "the number of entity blocks",
        "node blocks",
        layout(3, 1, 0),
        F::size,
    )?;
    let header = t.place();
    let n_nodes = t.count("the number of nodes", "nodes", node, F::size)?;
    let min_tag = t.size("the minimum node tag")?;
    let max_tag = t.size("the maximum node tag")?;
    let mut nodes = HashMap::with_capacity(n_nodes);
    for _ in 0..n_blocks {
        let dim = t.int("the entity dimension (0-3)")?;
        t.int("the entity tag")?;
        let parametric = t.int("the parametric flag (0 or 1)")?;
        let extra = if parametric != 0 {
            dim.clamp(0, 3) as u64
        } else {
            0
        };
        let n = t.count(
            "the number of nodes in the block",
            "nodes in the block",
            layout(0, 1, 3 + extra),
            F::size,
        )?;
        let mut tags = Vec::with_capacity(n);
        for _ in 0..n {
            let (at, tag) = t.node_tag(true)?;
            if !(min_tag..=max_tag).contains(&tag) {
                return Err(GmshError::Syntax {
                    file: t.file().into(),
                    at,
                    expected: format!(
                        "a node tag in [{min_tag}, {max_tag}], the range the section header announces"
                    ),
                    found: format!("`{tag}`"),
                });
            }
            tags.push((at, tag));
        }
        for (at, tag) in tags {
            let p = [t.coordinate("x")?, t.coordinate("y")?, t.coordinate("z")?];
            for _ in 0..extra {
                t.real("the node's parametric coordinates")?;
            }
            insert_node(&mut nodes, tag, p, at, t.file())?;
        }
    }
    if nodes.len() != n_nodes {
        return Err(GmshError::Syntax {
            file: t.file().into(),
            at: header,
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
fn element_type(kind: i64) -> Option<(Kind, usize)> {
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
    at: Place,
    /// All nodes as written (corners first).
    nodes: Vec<u64>,
}

struct LineElement {
    tag: u64,
    at: Place,
    ends: [u64; 2],
    /// The edge node of a 3-node (second-order) line.
    mid: Option<u64>,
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
    kind: i64,
    at: Place,
    element_nodes: Vec<u64>,
    groups: Vec<i64>,
    file: &str,
) -> Result<(), GmshError> {
    let (shape, _) = element_type(kind).expect("checked by the caller");
    for &n in &element_nodes {
        if !nodes.contains_key(&n) {
            return Err(GmshError::UnknownNode {
                file: file.into(),
                at,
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
            at,
            ends: [element_nodes[0], element_nodes[1]],
            mid: (kind == 8).then(|| element_nodes[2]),
            groups,
        }),
        Kind::Quad => out.quads.push(QuadElement {
            tag,
            at,
            nodes: element_nodes,
        }),
    }
    Ok(())
}

fn check_type(kind: i64, tag: u64, at: Place, file: &str) -> Result<usize, GmshError> {
    match element_type(kind) {
        Some((Kind::Triangle, _)) => Err(GmshError::Triangle {
            file: file.into(),
            at,
            element: tag,
            kind,
        }),
        Some((_, n)) => Ok(n),
        None => Err(GmshError::UnsupportedElement {
            file: file.into(),
            at,
            element: tag,
            kind,
        }),
    }
}

/// A tag read as an `int` that must not be negative (element tags of version 2).
fn element_tag<F: Fields>(t: &mut F) -> Result<u64, GmshError> {
    let at = t.place();
    let tag = t.int("an element tag")?;
    u64::try_from(tag).map_err(|_| GmshError::Syntax {
        file: t.file().into(),
        at,
        expected: "an element tag (≥ 0)".into(),
        found: format!("`{tag}`"),
    })
}

/// The node tags of one element (an `int` in version 2, a `size_t` in 4.1, as `size_t`
/// says); they are checked against `$Nodes` by `add_element`.
fn element_nodes<F: Fields>(t: &mut F, n: usize, size_t: bool) -> Result<Vec<u64>, GmshError> {
    let mut v = Vec::with_capacity(n);
    for _ in 0..n {
        v.push(t.node_tag(size_t)?.1);
    }
    Ok(v)
}

/// The physical group of a version-2 element: its first tag, 0 (or absent) for none.
fn first_group(tags: &[i64]) -> Vec<i64> {
    match tags.first() {
        Some(&g) if g != 0 => vec![g],
        _ => Vec::new(),
    }
}

fn parse_elements_v2_ascii(t: &mut Tokens, nodes: &Nodes) -> Result<Elements, GmshError> {
    // tag, type, number of tags and at least one node
    let n = t.count(
        "the number of elements",
        "elements",
        layout(4, 0, 0),
        Tokens::count_line,
    )?;
    let mut out = Elements::default();
    for _ in 0..n {
        let at = t.place();
        let tag = element_tag(t)?;
        let kind = t.int("an element type")?;
        let n_nodes = check_type(kind, tag, at, t.file)?;
        let n_tags = t.count("the number of tags", "tags", layout(1, 0, 0), Tokens::size)?;
        let mut tags = Vec::with_capacity(n_tags);
        for _ in 0..n_tags {
            tags.push(t.int("a tag")?);
        }
        let element_nodes = element_nodes(t, n_nodes, false)?;
        let file = t.file;
        add_element(
            &mut out,
            nodes,
            tag,
            kind,
            at,
            element_nodes,
            first_group(&tags),
            file,
        )?;
    }
    Ok(out)
}

/// Binary version-2 elements: after the count line, blocks of a header (type, number of
/// elements, number of tags) and the elements (tag, tags, nodes), all 4-byte `int`s.
fn parse_elements_v2_binary(r: &mut Binary, nodes: &Nodes) -> Result<Elements, GmshError> {
    let total = r.count(
        "the number of elements",
        "elements",
        layout(2, 0, 0),
        Binary::count_line,
    )?;
    let mut out = Elements::default();
    let mut read = 0;
    while read < total {
        let header = r.place();
        let kind = r.int("an element type (element block header)")?;
        let n_nodes = check_type(kind, 0, header, r.file)?;
        let count = r.int_count(
            "the number of elements in the block",
            "elements",
            layout(1, 0, 0),
        )?;
        let n_tags = r.int_count("the number of tags", "tags", layout(1, 0, 0))?;
        let per_element = layout(1 + n_tags as u64 + n_nodes as u64, 0, 0);
        r.fits(count as u64, header, per_element, "elements in the block")?;
        if read + count > total {
            return Err(GmshError::Syntax {
                file: r.file.into(),
                at: header,
                expected: format!(
                    "at most {} more elements, as the section's count announces",
                    total - read
                ),
                found: format!("a block of {count}"),
            });
        }
        for _ in 0..count {
            let at = r.place();
            let tag = element_tag(r)?;
            let mut tags = Vec::with_capacity(n_tags);
            for _ in 0..n_tags {
                tags.push(r.int("a tag")?);
            }
            let element_nodes = element_nodes(r, n_nodes, false)?;
            let file = r.file;
            add_element(
                &mut out,
                nodes,
                tag,
                kind,
                at,
                element_nodes,
                first_group(&tags),
                file,
            )?;
        }
        read += count;
    }
    Ok(out)
}

fn parse_elements_v41<F: Fields>(
    t: &mut F,
    nodes: &Nodes,
    curves: Option<&HashMap<i64, Vec<i64>>>,
) -> Result<Elements, GmshError> {
    let n_blocks = t.count(
        "the number of entity blocks",
        "element blocks",
        layout(3, 1, 0),
        F::size,
    )?;
    let header = t.place();
    // a tag and at least one node
    let n_elements = t.count(
        "the number of elements",
        "elements",
        layout(0, 2, 0),
        F::size,
    )?;
    t.size("the minimum element tag")?;
    t.size("the maximum element tag")?;
    let mut out = Elements::default();
    let mut count = 0;
    for _ in 0..n_blocks {
        let block = t.place();
        let dim = t.int("the entity dimension (0-3)")?;
        let entity = t.int("the entity tag")?;
        let kind = t.int("an element type")?;
        let n_nodes = match element_type(kind) {
            Some((_, n)) => n,
            // reported with the first element's tag below
            None => 1,
        };
        let n = t.count(
            "the number of elements in the block",
            "elements in the block",
            layout(0, 1 + n_nodes as u64, 0),
            F::size,
        )?;
        let groups = if dim == 1 && element_type(kind).is_some_and(|(k, _)| k == Kind::Line) {
            let unknown = || GmshError::UnknownEntity {
                file: t.file().into(),
                at: block,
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
            let at = t.place();
            let tag = t.size("an element tag")?;
            let n_nodes = check_type(kind, tag, at, t.file())?;
            let element_nodes = element_nodes(t, n_nodes, true)?;
            add_element(
                &mut out,
                nodes,
                tag,
                kind,
                at,
                element_nodes,
                groups.clone(),
                t.file(),
            )?;
            count += 1;
        }
    }
    if count != n_elements {
        return Err(GmshError::Syntax {
            file: t.file().into(),
            at: header,
            expected: format!("{n_elements} elements, as the section header announces"),
            found: format!("{count} elements in the blocks"),
        });
    }
    Ok(out)
}
// ---------------------------------------------------------------------------------------
// From elements to a QuadMesh

fn build_mesh(raw: RawMesh, names: &Names, file: &str) -> Result<QuadMesh, GmshError> {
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
    let xy = |tag: u64| [nodes[&tag][0], nodes[&tag][1]];
    let key = |a: usize, b: usize| if a < b { [a, b] } else { [b, a] };

    // Cells: counter-clockwise, non-degenerate, convex. Edge nodes of second-order quads
    // by edge (one node per edge), centre nodes by cell.
    let mut cells = Vec::with_capacity(elements.quads.len());
    let mut edge_node: HashMap<[usize; 2], u64> = HashMap::new();
    let mut centre_node: Vec<Option<u64>> = Vec::with_capacity(elements.quads.len());
    let mut record_edge_node = |a: u64, b: u64, m: u64, at: Place, element: u64| {
        let e = key(index[&a], index[&b]);
        match edge_node.insert(e, m) {
            Some(first) if first != m => Err(GmshError::EdgeNodeMismatch {
                file: file.into(),
                at,
                element,
                a,
                b,
                first,
                second: m,
            }),
            _ => Ok(()),
        }
    };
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
                at: q.at,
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
                    at: q.at,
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
                        at: q.at,
                        element: q.tag,
                        node: m,
                        a,
                        b,
                    });
                }
                record_edge_node(a, b, m, q.at, q.tag)?;
            }
        }
        centre_node.push(q.nodes.get(8).copied());
        cells.push(c);
    }
    // The edge nodes of second-order boundary lines: the same as the quads' where both give
    // one, the only ones where the quads are of first order.
    for l in &elements.lines {
        if let (Some(m), Some(_), Some(_)) = (l.mid, index.get(&l.ends[0]), index.get(&l.ends[1])) {
            record_edge_node(l.ends[0], l.ends[1], m, l.at, l.tag)?;
        }
    }
    let second_order = !edge_node.is_empty();

    // Edges and how many cells share each.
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
                at: l.at,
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
    let mesh_error = |source| GmshError::Mesh {
        file: file.into(),
        source,
    };
    let mut mesh = QuadMesh::new(vertices, cells, parts, &boundary).map_err(mesh_error)?;
    if second_order {
        // Edges without a node in the file (those of 4-node quads in a mixed mesh) keep
        // their straight midpoint, cells without a centre node (8-node quads) the centre
        // of their edges' transfinite map, which is the serendipity map's centre.
        let edge = mesh
            .edges
            .iter()
            .map(|&[a, b]| match edge_node.get(&[a, b]) {
                Some(&m) => xy(m),
                None => {
                    let (pa, pb) = (mesh.vertices[a], mesh.vertices[b]);
                    [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])]
                }
            })
            .collect();
        let gordon_hall = vec![[0.0; 2]; mesh.n_cells()];
        mesh.set_geometry_nodes(GeometryNodes {
            edge,
            centre: gordon_hall,
        })
        .map_err(mesh_error)?;
        let centre: Vec<[f64; 2]> = (0..mesh.n_cells())
            .map(|c| match centre_node[c] {
                Some(m) => xy(m),
                None => {
                    let g = mesh.cell_geometry(c);
                    let mut x = [0.0; 2];
                    for d in 0..2 {
                        x[d] = 0.5 * (g[4][d] + g[5][d] + g[6][d] + g[7][d])
                            - 0.25 * (g[0][d] + g[1][d] + g[2][d] + g[3][d]);
                    }
                    x
                }
            })
            .collect();
        let nodes = mesh.geometry_nodes.as_mut().expect("set above");
        nodes.centre = centre;
        // The Q2 map must not fold: det J > 0 at the corners and at the 3 × 3 Gauss points.
        let g3 = (0.6f64).sqrt();
        let mut points: Vec<[f64; 2]> = crate::fem::element::Q2_NODES[..4].to_vec();
        for s in [-g3, 0.0, g3] {
            for t in [-g3, 0.0, g3] {
                points.push([s, t]);
            }
        }
        for (c, q) in elements.quads.iter().enumerate() {
            let g = mesh.cell_geometry(c);
            for p in &points {
                let jac =
                    crate::fem::cell_map::map_jacobian(&g, &crate::fem::element::q2::gradients(*p));
                let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
                if det.is_nan() || det <= 0.0 {
                    return Err(GmshError::Folded {
                        file: file.into(),
                        at: q.at,
                        element: q.tag,
                        det,
                    });
                }
            }
        }
    }
    Ok(mesh)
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
        use crate::fem::dofmap::{DofMap, Field, FieldSet};
        let d = DofMap::new(&m, &FieldSet::new(&[Field::Phi]));
        assert_eq!(d.n_q2_nodes, 17 * 17);
    }

    #[test]
    fn nine_node_quads_keep_their_edge_and_centre_nodes() {
        let m = read("quad9_v22.msh").unwrap();
        assert_eq!(m.vertices.len(), 6);
        assert_eq!(m.n_cells(), 2);
        assert_eq!(
            part_edges(&m),
            named(&[("wall", 4), ("inflow", 1), ("outflow", 1)])
        );
        assert!((area(&m) - 2.0).abs() < 1e-15);
        // the cell geometry is the file's 9 nodes: cell 0 is nodes 1 3 13 11 | 2 8 12 6 | 7
        assert_eq!(
            m.cell_geometry(0),
            [
                [0.0, 0.0],
                [1.0, 0.0],
                [1.0, 1.0],
                [0.0, 1.0],
                [0.5, 0.0],
                [1.0, 0.5],
                [0.5, 1.0],
                [0.0, 0.5],
                [0.5, 0.5]
            ]
        );
        assert_eq!(m.refine().n_cells(), 8);
        // a centre node off the bilinear centre is the cell's own: refinement keeps it
        let text = std::fs::read_to_string(data("quad9_v22.msh")).unwrap();
        let moved = text.replacen("7 0.5 0.5 0", "7 0.55 0.45 0", 1);
        let m = parse_msh(&moved, "moved.msh").unwrap();
        assert_eq!(m.cell_geometry(0)[8], [0.55, 0.45]);
        let fine = m.refined(1);
        assert!(fine.vertices.contains(&[0.55, 0.45]));
        // … and one outside the cell folds its Q2 map
        let folded = text.replacen("7 0.5 0.5 0", "7 1.9 0.5 0", 1);
        let err = parse_msh(&folded, "f.msh").unwrap_err().to_string();
        assert!(
            err.starts_with("f.msh:34: the second-order quadrilateral element 1 is folded"),
            "{err}"
        );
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
                    at: Place::Line(24),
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
                at,
                expected,
                found,
                ..
            } => {
                assert_eq!(at, Place::Line(n));
                assert_eq!(expected, "y");
                assert_eq!(found, "`zero`");
            }
            e => panic!("unexpected {e:?}"),
        }
        // A missing end marker.
        let bad = good.replacen("$EndNodes", "", 1);
        let err = parse_msh(&bad, "t.msh").unwrap_err().to_string();
        assert!(err.contains("expected $EndNodes"), "{err}");
        // A file that says it is binary but holds text: no integer 1 after the header.
        let bin = good.replacen("2.2 0 8", "2.2 1 8", 1);
        let err = parse_msh(&bin, "t.msh").unwrap_err().to_string();
        assert!(
            err.starts_with("t.msh (byte 20): expected the integer 1 in binary"),
            "{err}"
        );
        // Unsupported versions.
        let v4 = good.replacen("2.2 0 8", "4 0 8", 1);
        assert!(matches!(
            parse_msh(&v4, "t.msh"),
            Err(GmshError::UnsupportedVersion {
                at: Place::Line(2),
                ..
            })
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

    fn gmsh_data(name: &str) -> Vec<u8> {
        std::fs::read(data("gmsh").join(name)).unwrap()
    }

    /// Offset just after the first line `$<section>` of a file.
    fn after(bytes: &[u8], section: &str) -> usize {
        let tag = format!("${section}\n");
        let at = (0..bytes.len())
            .find(|&i| (i == 0 || bytes[i - 1] == b'\n') && bytes[i..].starts_with(tag.as_bytes()))
            .unwrap_or_else(|| panic!("no {section}"));
        at + tag.len()
    }

    /// Corrupt counts, tags and truncations: each is a one-line error naming the file and the
    /// place, never a panic or an allocation from the count.
    #[test]
    fn corrupt_counts_and_truncations_are_syntax_errors() {
        let v22 = std::fs::read_to_string(data("square_2x2_v22.msh")).unwrap();
        let v41 = std::fs::read_to_string(data("square_2x2_v41.msh")).unwrap();
        let big = "99999999999";
        let max = "18446744073709551615";
        let text = |base: &str, from: &str, to: &str| {
            let t = base.replacen(from, to, 1);
            assert_ne!(t, base, "{from:?} not in the file");
            t.into_bytes()
        };
        let mut cases: Vec<(&str, Vec<u8>, String)> = vec![
            (
                "v2 node count",
                text(&v22, "$Nodes\n10", &format!("$Nodes\n{big}")),
                format!("t.msh:18: expected a number of nodes that the rest of the file can hold (at most 10, counting the values each needs), found `{big}`"),
            ),
            (
                "v2 node count u64::MAX",
                text(&v22, "$Nodes\n10", &format!("$Nodes\n{max}")),
                format!("t.msh:18: expected a number of nodes that the rest of the file can hold (at most 10, counting the values each needs), found `{max}`"),
            ),
            (
                "v2 negative node count",
                text(&v22, "$Nodes\n10", "$Nodes\n-1"),
                "t.msh:18: expected the number of nodes, found `-1`".into(),
            ),
            (
                "v2 element count",
                text(&v22, "$Elements\n13", &format!("$Elements\n{big}")),
                format!("t.msh:31: expected a number of elements that the rest of the file can hold (at most 24, counting the values each needs), found `{big}`"),
            ),
            (
                "v2 tag count",
                text(&v22, "\n2 1 2 1 1 1 5\n", &format!("\n2 1 {big} 1 1 1 5\n")),
                "t.msh:33: expected a number of tags that the rest of the file can hold".into(),
            ),
            (
                "v2 node tag 0",
                text(&v22, "\n1 0 0 0\n", "\n0 0 0 0\n"),
                "t.msh:19: expected a node tag (≥ 1), found `0` or a negative tag".into(),
            ),
            (
                "v2 element node out of range",
                text(&v22, "13 3 2 5 1 8 9 7 4", &format!("13 3 2 5 1 8 9 7 {max}")),
                format!("t.msh:44: expected a node tag (≥ 1), found `{max}`"),
            ),
            (
                "v2 element node not in $Nodes",
                text(&v22, "13 3 2 5 1 8 9 7 4", "13 3 2 5 1 8 9 7 2147483647"),
                "t.msh:44: element 13 refers to node 2147483647, which is not in $Nodes".into(),
            ),
            (
                "v2 NaN coordinate",
                text(&v22, "5 0.5 0 0", "5 NaN 0 0"),
                "t.msh:23: expected a finite x, found NaN".into(),
            ),
            (
                "v2 truncated",
                v22.as_bytes()[..v22.find("7 0.5 1 0").unwrap()].to_vec(),
                "t.msh:24: expected $EndNodes (section opened on line 17), found the end of the file".into(),
            ),
            (
                "v4.1 node count",
                text(&v41, "10 10 1 10", &format!("10 {max} 1 10")),
                format!("t.msh:27: expected a number of nodes that the rest of the file can hold (at most 20, counting the values each needs), found `{max}`"),
            ),
            (
                "v4.1 node block count",
                text(&v41, "10 10 1 10", &format!("{big} 10 1 10")),
                "expected a number of node blocks that the rest of the file can hold".into(),
            ),
            (
                "v4.1 nodes in a block",
                text(&v41, "0 1 0 1\n1\n", &format!("0 1 0 {big}\n1\n")),
                "expected a number of nodes in the block that the rest of the file can hold".into(),
            ),
            (
                "v4.1 node tag beyond the header's maximum",
                text(&v41, "10 10 1 10", "10 10 1 9"),
                "expected a node tag in [1, 9], the range the section header announces, found `10`".into(),
            ),
            (
                "v4.1 element count",
                text(&v41, "6 13 1 13", &format!("6 {max} 1 13")),
                "expected a number of elements that the rest of the file can hold".into(),
            ),
            (
                "v4.1 entity count",
                text(&v41, "5 4 1 0", &format!("5 {max} 1 0")),
                "t.msh:14: expected a number of curves that the rest of the file can hold".into(),
            ),
            (
                "v4.1 negative entity count",
                text(&v41, "5 4 1 0", "5 -4 1 0"),
                "t.msh:14: expected the number of curve entities, found `-4`".into(),
            ),
        ];
        // binary files written by Gmsh
        let b41 = gmsh_data("holed_rectangle_r0_o1_v4.1_binary.msh");
        let nodes = after(&b41, "Nodes");
        let elements = after(&b41, "Elements");
        let mut m = b41.clone();
        m[nodes + 8..nodes + 16].copy_from_slice(&u64::MAX.to_le_bytes());
        cases.push((
            "binary v4.1 node count",
            m,
            format!(
                "t.msh (byte {}): expected a number of nodes that the rest of the file can hold",
                nodes + 8
            ),
        ));
        let mut m = b41.clone();
        m[elements..elements + 8].copy_from_slice(&99_999_999_999u64.to_le_bytes());
        cases.push((
            "binary v4.1 element block count",
            m,
            format!("t.msh (byte {elements}): expected a number of element blocks that the rest of the file can hold"),
        ));
        cases.push((
            "binary v4.1 truncated in the nodes",
            b41[..nodes + 100].to_vec(),
            format!("t.msh (byte {nodes}): expected a number of node blocks that the rest of the file can hold (at most 4, counting the bytes each needs), found `36`"),
        ));
        let b22 = gmsh_data("holed_rectangle_r0_o1_v2.2_binary.msh");
        let count = after(&b22, "Nodes");
        let mut m = b22[..count].to_vec();
        m.extend_from_slice(big.as_bytes());
        m.extend_from_slice(&b22[b22[count..].iter().position(|&b| b == b'\n').unwrap() + count..]);
        cases.push((
            "binary v2.2 node count",
            m,
            "expected a number of nodes that the rest of the file can hold".into(),
        ));
        let header = after(&b22, "Elements");
        let header = header + b22[header..].iter().position(|&b| b == b'\n').unwrap() + 1;
        let mut m = b22.clone();
        m[header + 4..header + 8].copy_from_slice(&i32::MAX.to_le_bytes());
        cases.push((
            "binary v2.2 element block count",
            m,
            format!("t.msh (byte {}): expected a number of elements that the rest of the file can hold (at most 617, counting the bytes each needs), found `2147483647`", header + 4),
        ));
        cases.push((
            "binary v2.2 truncated in the elements",
            b22[..header + 30].to_vec(),
            format!("t.msh (byte {}): expected a number of elements that the rest of the file can hold (at most 3, counting the bytes each needs), found `68`", after(&b22, "Elements")),
        ));
        let end = after(&b22, "EndNodes") - "\n$EndNodes\n".len();
        cases.push((
            "binary v2.2 cut after the node data",
            b22[..end].to_vec(),
            format!("t.msh (byte {end}): expected $EndNodes (the counts at the start of the section are used up), found the end of the file"),
        ));
        for (what, bytes, expected) in cases {
            let err = parse_msh_bytes(&bytes, "t.msh")
                .map(|_| ())
                .unwrap_err()
                .to_string();
            assert!(!err.contains('\n'), "{what}: not one line: {err}");
            assert!(err.starts_with("t.msh"), "{what}: {err}");
            assert!(
                err.contains(&expected),
                "{what}: {err}\n  expected: {expected}"
            );
        }
    }

    /// A binary file of the other byte order (the integer 1 after the header tells): the
    /// 2.2 layout byte-swapped field by field reads as the same mesh.
    #[test]
    fn big_endian_binary_files_are_read() {
        let le = gmsh_data("holed_rectangle_r0_o2_v2.2_binary.msh");
        let mut be = le.clone();
        let swap = |b: &mut [u8], at: usize, width: usize| b[at..at + width].reverse();
        let format = after(&le, "MeshFormat");
        let one = format + le[format..].iter().position(|&b| b == b'\n').unwrap() + 1;
        swap(&mut be, one, 4);
        let count_line = |at: usize| -> (usize, usize) {
            let end = at + le[at..].iter().position(|&b| b == b'\n').unwrap();
            let n = std::str::from_utf8(&le[at..end])
                .unwrap()
                .trim()
                .parse()
                .unwrap();
            (n, end + 1)
        };
        let int = |at: usize| i32::from_le_bytes(le[at..at + 4].try_into().unwrap()) as usize;
        let (n, mut at) = count_line(after(&le, "Nodes"));
        for _ in 0..n {
            swap(&mut be, at, 4);
            for k in 0..3 {
                swap(&mut be, at + 4 + 8 * k, 8);
            }
            at += 28;
        }
        let (n, mut at) = count_line(after(&le, "Elements"));
        let mut read = 0;
        while read < n {
            let (kind, count, ntags) = (int(at), int(at + 4), int(at + 8));
            let nodes = element_type(kind as i64).unwrap().1;
            let ints = 3 + count * (1 + ntags + nodes);
            for k in 0..ints {
                swap(&mut be, at + 4 * k, 4);
            }
            at += 4 * ints;
            read += count;
        }
        assert_ne!(be, le);
        let a = parse_msh_bytes(&le, "le.msh").unwrap();
        let b = parse_msh_bytes(&be, "be.msh").unwrap();
        assert_eq!(a.vertices, b.vertices);
        assert_eq!(a.cells, b.cells);
        assert_eq!(a.edge_boundary, b.edge_boundary);
        assert_eq!(a.geometry_nodes, b.geometry_nodes);
    }
}
