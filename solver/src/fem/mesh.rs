//! Quadrilateral meshes and their hierarchical refinement (thesis §2.4, SPEC §2).
//!
//! Level L+1 is level L with every cell split in four through its edge midpoints and its
//! centre. A boundary edge belongs to a named boundary part; where that part carries an exact
//! curve (a circular arc), new boundary nodes are projected onto it, so that refinement
//! converges to the true domain instead of to the coarse polygon; `refined` then places the
//! interior nodes of coarse cells with a curved edge by the cell's transfinite map, so the
//! fine cells near the curve become parallelograms as h → 0.
//!
//! A mesh may also carry its own geometry nodes ([`GeometryNodes`]: the edge-midpoint and
//! centre nodes of a second-order mesh file). Its cells are then the isoparametric Q2 cells
//! of those 9 nodes, and refinement subdivides each coarse cell's Q2 map, so that new
//! nodes stay on the piecewise-quadratic boundary the file defines. Where an exact curve is
//! attached to a boundary part as well ([`QuadMesh::attach_curve`]), the curve wins on
//! that part.

use std::collections::HashMap;

use crate::fem::element::q2;

/// The exact shape of a boundary part, used to place refined boundary nodes.
#[derive(Debug, Clone, PartialEq)]
pub enum Curve {
    /// A straight segment: midpoints stay where linear interpolation puts them.
    Straight,
    /// A circle (arc) of the given centre and radius: nodes are projected radially.
    Circle { centre: [f64; 2], radius: f64 },
    /// The straight line through `from` and `to`: nodes are projected orthogonally. On a
    /// mesh without geometry nodes it places nodes as `Straight` does; on one with them (a
    /// second-order file) it replaces the file's edge nodes of the part by points of the
    /// line.
    Line { from: [f64; 2], to: [f64; 2] },
}

impl Curve {
    /// The point of the curve that represents `p` (identity for straight parts).
    pub fn project(&self, p: [f64; 2]) -> [f64; 2] {
        match self {
            Curve::Straight => p,
            Curve::Circle { centre, radius } => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let r = (dx * dx + dy * dy).sqrt();
                [centre[0] + radius * dx / r, centre[1] + radius * dy / r]
            }
            Curve::Line { from, to } => {
                let d = [to[0] - from[0], to[1] - from[1]];
                let s = ((p[0] - from[0]) * d[0] + (p[1] - from[1]) * d[1])
                    / (d[0] * d[0] + d[1] * d[1]);
                [from[0] + s * d[0], from[1] + s * d[1]]
            }
        }
    }

    /// Distance of `p` from the curve (0 for straight parts; NaN at a circle's centre).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let q = self.project(p);
        (p[0] - q[0]).hypot(p[1] - q[1])
    }

    /// Whether the curve places nodes itself (anything but `Straight`).
    pub fn is_exact(&self) -> bool {
        !matches!(self, Curve::Straight)
    }

    /// Checks the curve's parameters: finite, a positive radius, two distinct points.
    pub fn check(&self) -> Result<(), CurveError> {
        let finite = |p: &[f64; 2]| p.iter().all(|v| v.is_finite());
        let bad = |message: String| Err(CurveError::Parameters { message });
        match self {
            Curve::Straight => Ok(()),
            Curve::Circle { centre, .. } if !finite(centre) => {
                bad(format!("the centre must be finite, got {centre:?}"))
            }
            Curve::Circle { radius, .. } if !(radius.is_finite() && *radius > 0.0) => bad(format!(
                "the radius must be a positive finite number, got {radius}"
            )),
            Curve::Line { from, to } if !(finite(from) && finite(to)) => bad(format!(
                "the points must be finite, got {from:?} and {to:?}"
            )),
            Curve::Line { from, to } if from == to => bad(format!(
                "`from` and `to` must be two different points, got {from:?} twice"
            )),
            _ => Ok(()),
        }
    }
}

/// Why a curve could not be attached to a boundary part ([`QuadMesh::attach_curve`]).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CurveError {
    #[error("the mesh has no boundary part \"{name}\"; it has: {parts}")]
    UnknownPart { name: String, parts: String },
    #[error("{message}")]
    Parameters { message: String },
    #[error("the node ({x}, {y}) of boundary part \"{part}\" is {distance:.3e} from the curve; expected the curve through the part's nodes (within {tolerance:.3e}, 1e-3 of the part's shortest edge)")]
    FarFromNodes {
        part: String,
        x: f64,
        y: f64,
        distance: f64,
        tolerance: f64,
    },
    #[error("the edge from ({}, {}) to ({}, {}) of boundary part \"{part}\" spans {degrees:.0}° of the circle; expected at most 120° per coarse edge (refine the coarse mesh)", a[0], a[1], b[0], b[1])]
    ArcTooLong {
        part: String,
        a: [f64; 2],
        b: [f64; 2],
        degrees: f64,
    },
}

/// Geometry nodes that a mesh carries instead of computing them: the midpoint node of every
/// edge and the centre node of every cell, as a second-order mesh file gives them. The cell
/// map is then the Q2 interpolant of the cell's vertices and these nodes (isoparametric),
/// on every level of refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryNodes {
    /// Indexed like `QuadMesh::edges`.
    pub edge: Vec<[f64; 2]>,
    /// Indexed like `QuadMesh::cells`.
    pub centre: Vec<[f64; 2]>,
}

/// A named part of the boundary ("left", "inflow", "cylinder", …).
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryPart {
    pub name: String,
    pub curve: Curve,
}

/// Two boundary parts (their indices in `boundary_parts`) identified by a translation: the
/// Q2 node at `p` on `parts[1]` is the node at `p − translation` on `parts[0]` (built and
/// checked by `fem::periodic`).
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicPair {
    pub parts: [usize; 2],
    pub translation: [f64; 2],
}

/// A conforming quadrilateral mesh. Cells list their vertices counter-clockwise; the local
/// edge k joins vertices k and k+1 (mod 4), matching the Q2 node order of `element`.
#[derive(Debug, Clone)]
pub struct QuadMesh {
    pub vertices: Vec<[f64; 2]>,
    pub cells: Vec<[usize; 4]>,
    /// Unique edges as vertex pairs (smaller index first).
    pub edges: Vec<[usize; 2]>,
    /// For each cell, its four edges in local order.
    pub cell_edges: Vec<[usize; 4]>,
    /// For each edge, the boundary part it lies on (None for interior edges).
    pub edge_boundary: Vec<Option<usize>>,
    pub boundary_parts: Vec<BoundaryPart>,
    /// The mesh's own edge and centre nodes (None: computed from the vertices and the
    /// boundary curves, see `edge_midpoint` and `cell_geometry`).
    pub geometry_nodes: Option<GeometryNodes>,
    /// Pairs of boundary parts identified by a translation (`fem::periodic`); kept by
    /// refinement.
    pub periodic: Vec<PeriodicPair>,
}

/// The lower left corner, in the parent's unit square, of the children 0..4 of `refine`
/// (child k keeps parent vertex k; all have the parent's orientation).
const CHILD_ORIGIN: [[f64; 2]; 4] = [[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]];

/// The 9 Q2 geometry nodes of the square [s0, s0 + size] × [t0, t0 + size] of a cell's unit
/// square under `map` (in Q2 local order: vertices, edge midpoints, centre).
fn sub_square_nodes(
    map: impl Fn(f64, f64) -> [f64; 2],
    [s0, t0]: [f64; 2],
    size: f64,
) -> [[f64; 2]; 9] {
    crate::fem::element::Q2_NODES
        .map(|[xi, eta]| map(s0 + 0.5 * size * (xi + 1.0), t0 + 0.5 * size * (eta + 1.0)))
}

/// The Q2 interpolant of the 9 geometry nodes `g` at (s, t) ∈ [0, 1]².
fn q2_map(g: &[[f64; 2]; 9], s: f64, t: f64) -> [f64; 2] {
    let v = q2::values([2.0 * s - 1.0, 2.0 * t - 1.0]);
    let mut x = [0.0; 2];
    for a in 0..9 {
        x[0] += v[a] * g[a][0];
        x[1] += v[a] * g[a][1];
    }
    x
}

/// The zig-zag amplitude a of [`QuadMesh::trapezoidal_unit_square`], in units of h: the
/// vertical sides of its interior cells are (1 ∓ 2a) h = 2h/3 and 4h/3 long (ratio 1 : 2).
pub const TRAPEZOID_ZIGZAG: f64 = 1.0 / 6.0;

/// Why a coarse mesh was rejected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeshError {
    #[error("cell {cell} is not counter-clockwise or is degenerate (signed area {area:.3e})")]
    Orientation { cell: usize, area: f64 },
    #[error("edge ({a}, {b}) is shared by more than two cells")]
    NonManifold { a: usize, b: usize },
    #[error("boundary edge ({a}, {b}) has no boundary part assigned")]
    UnmarkedBoundary { a: usize, b: usize },
    #[error("edge ({a}, {b}) was marked as boundary but is not on the boundary")]
    NotABoundaryEdge { a: usize, b: usize },
    #[error("vertex index {index} out of range (mesh has {count} vertices)")]
    VertexIndex { index: usize, count: usize },
    #[error("{what}: {got} geometry nodes given for {expected}")]
    GeometryNodeCount {
        what: &'static str,
        got: usize,
        expected: usize,
    },
}

impl QuadMesh {
    /// Builds the edge topology of a coarse mesh. `boundary_edges` gives each boundary edge
    /// (as a vertex pair, any order) with the index of its part in `boundary_parts`.
    pub fn new(
        vertices: Vec<[f64; 2]>,
        cells: Vec<[usize; 4]>,
        boundary_parts: Vec<BoundaryPart>,
        boundary_edges: &[([usize; 2], usize)],
    ) -> Result<Self, MeshError> {
        let nv = vertices.len();
        for c in &cells {
            for &v in c {
                if v >= nv {
                    return Err(MeshError::VertexIndex {
                        index: v,
                        count: nv,
                    });
                }
            }
        }
        let mut edge_index: HashMap<[usize; 2], usize> = HashMap::new();
        let mut edges = Vec::new();
        let mut edge_cells: Vec<u8> = Vec::new();
        let mut cell_edges = Vec::with_capacity(cells.len());
        for (ci, c) in cells.iter().enumerate() {
            let area = signed_area(&[
                vertices[c[0]],
                vertices[c[1]],
                vertices[c[2]],
                vertices[c[3]],
            ]);
            if area <= 0.0 {
                return Err(MeshError::Orientation { cell: ci, area });
            }
            let mut ce = [0; 4];
            for k in 0..4 {
                let key = edge_key(c[k], c[(k + 1) % 4]);
                let e = *edge_index.entry(key).or_insert_with(|| {
                    edges.push(key);
                    edge_cells.push(0);
                    edges.len() - 1
                });
                edge_cells[e] += 1;
                if edge_cells[e] > 2 {
                    return Err(MeshError::NonManifold {
                        a: key[0],
                        b: key[1],
                    });
                }
                ce[k] = e;
            }
            cell_edges.push(ce);
        }
        let mut edge_boundary = vec![None; edges.len()];
        for (pair, part) in boundary_edges {
            let key = edge_key(pair[0], pair[1]);
            match edge_index.get(&key) {
                Some(&e) if edge_cells[e] == 1 => edge_boundary[e] = Some(*part),
                _ => {
                    return Err(MeshError::NotABoundaryEdge {
                        a: key[0],
                        b: key[1],
                    })
                }
            }
        }
        for (e, &n) in edge_cells.iter().enumerate() {
            if n == 1 && edge_boundary[e].is_none() {
                return Err(MeshError::UnmarkedBoundary {
                    a: edges[e][0],
                    b: edges[e][1],
                });
            }
        }
        Ok(Self {
            vertices,
            cells,
            edges,
            cell_edges,
            edge_boundary,
            boundary_parts,
            geometry_nodes: None,
            periodic: Vec::new(),
        })
    }

    /// Gives the mesh its own geometry nodes ([`GeometryNodes`]): `edge[e]` is the midpoint
    /// node of edge e, `centre[c]` the centre node of cell c.
    pub fn set_geometry_nodes(&mut self, nodes: GeometryNodes) -> Result<(), MeshError> {
        for (what, got, expected) in [
            ("edges", nodes.edge.len(), self.edges.len()),
            ("cells", nodes.centre.len(), self.cells.len()),
        ] {
            if got != expected {
                return Err(MeshError::GeometryNodeCount {
                    what,
                    got,
                    expected,
                });
            }
        }
        self.geometry_nodes = Some(nodes);
        Ok(())
    }

    /// Attaches an exact curve to the boundary part `name`, as deal.II attaches a manifold
    /// to a boundary id: from then on `edge_midpoint` and refinement place that part's nodes
    /// on the curve, and `refined` places the nodes inside the coarse cells along it by
    /// their transfinite maps. The part's vertices (and, on a mesh with geometry nodes, its
    /// edge nodes) must lie on the curve to 1e-3 of the part's shortest edge, so that moving
    /// them onto it cannot fold a cell; they are then projected onto it exactly.
    pub fn attach_curve(&mut self, name: &str, curve: Curve) -> Result<(), CurveError> {
        curve.check()?;
        let part = self
            .boundary_part(name)
            .ok_or_else(|| CurveError::UnknownPart {
                name: name.into(),
                parts: self
                    .boundary_parts
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })?;
        let edges: Vec<usize> = (0..self.edges.len())
            .filter(|&e| self.edge_boundary[e] == Some(part))
            .collect();
        let length = |e: usize| {
            let [a, b] = self.edges[e].map(|v| self.vertices[v]);
            (a[0] - b[0]).hypot(a[1] - b[1])
        };
        let tolerance = 1e-3
            * edges
                .iter()
                .map(|&e| length(e))
                .fold(f64::INFINITY, f64::min);
        for &e in &edges {
            let mut points = vec![
                self.vertices[self.edges[e][0]],
                self.vertices[self.edges[e][1]],
            ];
            if let Some(g) = &self.geometry_nodes {
                points.push(g.edge[e]);
            }
            for p in points {
                let distance = curve.distance(p);
                // NaN: a node at a circle's centre
                if distance.is_nan() || distance > tolerance {
                    return Err(CurveError::FarFromNodes {
                        part: name.into(),
                        x: p[0],
                        y: p[1],
                        distance,
                        tolerance,
                    });
                }
            }
            if let Curve::Circle { centre, .. } = curve {
                let [a, b] = self.edges[e].map(|v| self.vertices[v]);
                let angle = |p: [f64; 2]| (p[1] - centre[1]).atan2(p[0] - centre[0]);
                let mut span = (angle(b) - angle(a)).abs();
                if span > std::f64::consts::PI {
                    span = 2.0 * std::f64::consts::PI - span;
                }
                if span.to_degrees() > 120.0 {
                    return Err(CurveError::ArcTooLong {
                        part: name.into(),
                        a,
                        b,
                        degrees: span.to_degrees(),
                    });
                }
            }
        }
        for &e in &edges {
            for v in self.edges[e] {
                self.vertices[v] = curve.project(self.vertices[v]);
            }
        }
        self.boundary_parts[part].curve = curve;
        // the part's own edge nodes become the curve's (`edge_midpoint` uses the curve)
        let midpoints: Vec<(usize, [f64; 2])> =
            edges.iter().map(|&e| (e, self.edge_midpoint(e))).collect();
        if let Some(g) = &mut self.geometry_nodes {
            for (e, m) in midpoints {
                g.edge[e] = m;
            }
        }
        Ok(())
    }

    /// The rectangle [x0, x1] × [y0, y1] as nx × ny equal cells, with boundary parts
    /// "bottom", "right", "top", "left" (indices 0..4).
    pub fn rectangle(x: [f64; 2], y: [f64; 2], nx: usize, ny: usize) -> Self {
        let mut vertices = Vec::with_capacity((nx + 1) * (ny + 1));
        for j in 0..=ny {
            for i in 0..=nx {
                vertices.push([
                    x[0] + (x[1] - x[0]) * i as f64 / nx as f64,
                    y[0] + (y[1] - y[0]) * j as f64 / ny as f64,
                ]);
            }
        }
        let id = |i: usize, j: usize| j * (nx + 1) + i;
        let mut cells = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                cells.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let mut bnd = Vec::new();
        for i in 0..nx {
            bnd.push(([id(i, 0), id(i + 1, 0)], 0));
            bnd.push(([id(i, ny), id(i + 1, ny)], 2));
        }
        for j in 0..ny {
            bnd.push(([id(nx, j), id(nx, j + 1)], 1));
            bnd.push(([id(0, j), id(0, j + 1)], 3));
        }
        let parts = ["bottom", "right", "top", "left"]
            .iter()
            .map(|n| BoundaryPart {
                name: n.to_string(),
                curve: Curve::Straight,
            })
            .collect();
        Self::new(vertices, cells, parts, &bnd).expect("a rectangle is a valid mesh")
    }

    /// The unit square at level L: 2^L × 2^L cells, made by L refinements of one cell.
    pub fn unit_square(level: usize) -> Self {
        Self::rectangle([0.0, 1.0], [0.0, 1.0], 1, 1).refined(level)
    }

    /// The square [−1, 1]² at level L (2^L × 2^L cells; level 1 = 2 × 2, thesis Table 4.1).
    pub fn square_pm1(level: usize) -> Self {
        Self::rectangle([-1.0, 1.0], [-1.0, 1.0], 1, 1).refined(level)
    }

    pub fn n_cells(&self) -> usize {
        self.cells.len()
    }

    /// Index of a boundary part by name.
    pub fn boundary_part(&self, name: &str) -> Option<usize> {
        self.boundary_parts.iter().position(|p| p.name == name)
    }

    /// Position of the midpoint node of edge `e`: on the exact curve for boundary edges of
    /// a part with one (isoparametric Q2, SPEC §2), else the mesh's own edge node where it
    /// has [`GeometryNodes`], else the straight midpoint.
    pub fn edge_midpoint(&self, e: usize) -> [f64; 2] {
        let [a, b] = self.edges[e];
        let (pa, pb) = (self.vertices[a], self.vertices[b]);
        let mid = [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])];
        match (self.edge_boundary[e], &self.geometry_nodes) {
            (Some(part), _) if self.boundary_parts[part].curve.is_exact() => {
                self.boundary_parts[part].curve.project(mid)
            }
            (_, Some(g)) => g.edge[e],
            _ => mid,
        }
    }

    /// The 9 geometry nodes of a cell in Q2 local order. The centre is the mesh's own
    /// centre node where it has [`GeometryNodes`]; otherwise it is placed by transfinite
    /// (Gordon–Hall) blending, ½ Σ midpoints − ¼ Σ vertices, which is the bilinear centre on
    /// straight cells and follows a curved edge otherwise.
    pub fn cell_geometry(&self, c: usize) -> [[f64; 2]; 9] {
        let mut g = [[0.0; 2]; 9];
        for k in 0..4 {
            g[k] = self.vertices[self.cells[c][k]];
            g[4 + k] = self.edge_midpoint(self.cell_edges[c][k]);
        }
        g[8] = match &self.geometry_nodes {
            Some(nodes) => nodes.centre[c],
            None => gordon_hall_centre(&g),
        };
        g
    }

    /// One level of uniform refinement: each cell into four, numbered so that the children
    /// of cell c are 4c..4c+4 (vertex k of the parent is vertex k of child k).
    pub fn refine(&self) -> Self {
        let nv = self.vertices.len();
        let ne = self.edges.len();
        let mut vertices = self.vertices.clone();
        vertices.reserve(ne + self.cells.len());
        for e in 0..ne {
            vertices.push(self.edge_midpoint(e));
        }
        for c in 0..self.cells.len() {
            vertices.push(self.cell_geometry(c)[8]);
        }
        let mut cells = Vec::with_capacity(4 * self.cells.len());
        for (c, cell) in self.cells.iter().enumerate() {
            let m: Vec<usize> = (0..4).map(|k| nv + self.cell_edges[c][k]).collect();
            let z = nv + ne + c;
            // child k keeps parent vertex k; its local vertex 0 is that vertex so that
            // orientation is preserved.
            cells.push([cell[0], m[0], z, m[3]]);
            cells.push([m[0], cell[1], m[1], z]);
            cells.push([z, m[1], cell[2], m[2]]);
            cells.push([m[3], z, m[2], cell[3]]);
        }
        let mut bnd = Vec::new();
        for (e, part) in self.edge_boundary.iter().enumerate() {
            if let Some(part) = part {
                let [a, b] = self.edges[e];
                bnd.push(([a, nv + e], *part));
                bnd.push(([nv + e, b], *part));
            }
        }
        let mut fine = Self::new(vertices, cells, self.boundary_parts.clone(), &bnd)
            .expect("refinement of a valid mesh is valid");
        // a translation maps the refined nodes of one part onto the other's as it did the
        // coarse ones (straight or translated curves); `check_periodic` verifies it
        fine.periodic = self.periodic.clone();
        if self.geometry_nodes.is_some() {
            // The children's edge and centre nodes are the parent's Q2 map at their places:
            // a Q2 map restricted to a quarter of its square is the Q2 interpolant of its
            // values there, so the refined cells are exactly the coarse ones, subdivided.
            let mut nodes = GeometryNodes {
                edge: vec![[0.0; 2]; fine.edges.len()],
                centre: vec![[0.0; 2]; fine.n_cells()],
            };
            for c in 0..self.n_cells() {
                let g = self.cell_geometry(c);
                for (k, origin) in CHILD_ORIGIN.into_iter().enumerate() {
                    let f = 4 * c + k;
                    let child = sub_square_nodes(|s, t| q2_map(&g, s, t), origin, 0.5);
                    for j in 0..4 {
                        nodes.edge[fine.cell_edges[f][j]] = child[4 + j];
                    }
                    nodes.centre[f] = child[8];
                }
            }
            fine.geometry_nodes = Some(nodes);
        }
        fine
    }

    /// `levels` successive refinements.
    ///
    /// Where a coarse cell has a curved boundary edge, the new vertices inside it are then
    /// placed by the cell's transfinite (Gordon–Hall) map with the exact curve
    /// (`transfinite_point`), not by the recursive midpoints of `refine`. The boundary nodes
    /// are the same either way; what changes is the interior. Recursive midpoints blend the
    /// curve in only one coarse cell deep, which leaves kinks of size O(H²) (H the coarse
    /// cell size) along every coarse-level line, so the fine cells next to the curve never
    /// become parallelograms as h → 0. Point values at the curve (the DFG Δp, SPEC §5) then
    /// converge at a reduced order. The global map gives a smooth family of meshes.
    /// (deal.II's `TransfiniteInterpolationManifold` is the same construction.)
    pub fn refined(&self, levels: usize) -> Self {
        let mut m = self.clone();
        for _ in 0..levels {
            m = m.refine();
        }
        if levels > 0 {
            self.place_by_transfinite_maps(&mut m, levels);
        }
        m
    }

    /// Whether local edge `k` of cell `c` lies on a boundary part with an exact curve.
    fn edge_is_curved(&self, c: usize, k: usize) -> bool {
        self.edge_boundary[self.cell_edges[c][k]]
            .is_some_and(|part| self.boundary_parts[part].curve.is_exact())
    }

    /// The point of local edge `k` of cell `c` at parameter u ∈ [0, 1] (from vertex k to
    /// vertex k+1): uniform in angle on circular arcs, which is where `refine`'s radial
    /// projection of chord midpoints puts the boundary nodes; on other edges of a mesh with
    /// geometry nodes the quadratic through the two vertices and the edge node (at u = ½),
    /// which is the trace of the Q2 cell map; linear otherwise.
    fn edge_point(&self, c: usize, k: usize, u: f64) -> [f64; 2] {
        let (pa, pb) = (
            self.vertices[self.cells[c][k]],
            self.vertices[self.cells[c][(k + 1) % 4]],
        );
        let e = self.cell_edges[c][k];
        let straight = [pa[0] + u * (pb[0] - pa[0]), pa[1] + u * (pb[1] - pa[1])];
        let quadratic = |m: [f64; 2]| {
            let (la, lm, lb) = (
                (1.0 - u) * (1.0 - 2.0 * u),
                4.0 * u * (1.0 - u),
                u * (2.0 * u - 1.0),
            );
            [
                la * pa[0] + lm * m[0] + lb * pb[0],
                la * pa[1] + lm * m[1] + lb * pb[1],
            ]
        };
        let curve = self.edge_boundary[e]
            .map(|p| &self.boundary_parts[p].curve)
            .filter(|c| c.is_exact());
        match curve {
            Some(Curve::Circle { centre, radius }) => {
                let a0 = (pa[1] - centre[1]).atan2(pa[0] - centre[0]);
                let a1 = (pb[1] - centre[1]).atan2(pb[0] - centre[0]);
                // the arc between the two vertices is the short one: |Δ| < π
                let mut da = a1 - a0;
                if da > std::f64::consts::PI {
                    da -= 2.0 * std::f64::consts::PI;
                } else if da < -std::f64::consts::PI {
                    da += 2.0 * std::f64::consts::PI;
                }
                let a = a0 + u * da;
                [centre[0] + radius * a.cos(), centre[1] + radius * a.sin()]
            }
            Some(_) => straight,
            None => match &self.geometry_nodes {
                Some(g) => quadratic(g.edge[e]),
                None => straight,
            },
        }
    }

    /// The transfinite (Gordon–Hall 1973) map of coarse cell `c` at (s, t) ∈ [0, 1]²,
    /// vertex 0 at (0, 0), 1 at (1, 0), 2 at (1, 1), 3 at (0, 1): the sum of the four edge
    /// curves blended linearly across the cell, minus the bilinear map of the corners.
    ///
    /// On a mesh with geometry nodes the bubble 16 s(1−s) t(1−t) d is added, d the centre
    /// node's offset from the Gordon–Hall centre, so that the map passes through the centre
    /// node: on a cell with quadratic edges the map is then exactly the Q2 interpolant of
    /// its 9 nodes (both are in Q2 and agree at the nodes), and along an exact curve it is
    /// the transfinite map of the curve with that cell's interior shape.
    pub fn transfinite_point(&self, c: usize, s: f64, t: f64) -> [f64; 2] {
        let p = |k: usize| self.vertices[self.cells[c][k]];
        let bottom = self.edge_point(c, 0, s);
        let right = self.edge_point(c, 1, t);
        let top = self.edge_point(c, 2, 1.0 - s);
        let left = self.edge_point(c, 3, 1.0 - t);
        let mut x = [0.0; 2];
        for d in 0..2 {
            let bilinear = (1.0 - s) * (1.0 - t) * p(0)[d]
                + s * (1.0 - t) * p(1)[d]
                + s * t * p(2)[d]
                + (1.0 - s) * t * p(3)[d];
            x[d] =
                (1.0 - t) * bottom[d] + t * top[d] + (1.0 - s) * left[d] + s * right[d] - bilinear;
        }
        if self.geometry_nodes.is_some() {
            let g = self.cell_geometry(c);
            let gh = gordon_hall_centre(&g);
            let bubble = 16.0 * s * (1.0 - s) * t * (1.0 - t);
            for d in 0..2 {
                x[d] += bubble * (g[8][d] - gh[d]);
            }
        }
        x
    }

    /// Re-places the vertices of `fine` (this mesh refined `levels` times by `refine`) that
    /// lie inside or on coarse cells with a curved edge at their transfinite-map position;
    /// on a mesh with geometry nodes, the fine cells' edge and centre nodes there too.
    /// Relies on `refine`'s numbering: the children of cell c are 4c..4c+4 with child k in
    /// quadrant k of the parent's reference square and the same orientation, so fine cell f
    /// descends from coarse cell f >> 2·levels along the base-4 digits of f.
    fn place_by_transfinite_maps(&self, fine: &mut QuadMesh, levels: usize) {
        let curved: Vec<bool> = (0..self.n_cells())
            .map(|c| (0..4).any(|k| self.edge_is_curved(c, k)))
            .collect();
        if !curved.iter().any(|&b| b) {
            return;
        }
        let coarse_nv = self.vertices.len();
        let size = 0.5_f64.powi(levels as i32);
        for f in 0..fine.n_cells() {
            let c = f >> (2 * levels);
            if !curved[c] {
                continue;
            }
            let (mut s0, mut t0, mut h) = (0.0, 0.0, 1.0);
            for l in (0..levels).rev() {
                h *= 0.5;
                match (f >> (2 * l)) & 3 {
                    1 => s0 += h,
                    2 => {
                        s0 += h;
                        t0 += h;
                    }
                    3 => t0 += h,
                    _ => {}
                }
            }
            let corners = [
                (s0, t0),
                (s0 + size, t0),
                (s0 + size, t0 + size),
                (s0, t0 + size),
            ];
            for (k, (s, t)) in corners.into_iter().enumerate() {
                let v = fine.cells[f][k];
                // the coarse vertices stay exactly where the coarse mesh has them
                if v >= coarse_nv {
                    fine.vertices[v] = self.transfinite_point(c, s, t);
                }
            }
            if let Some(nodes) = &mut fine.geometry_nodes {
                let g = sub_square_nodes(|s, t| self.transfinite_point(c, s, t), [s0, t0], size);
                for j in 0..4 {
                    nodes.edge[fine.cell_edges[f][j]] = g[4 + j];
                }
                nodes.centre[f] = g[8];
            }
        }
    }

    /// Moves every vertex that is not on the boundary by `map`, for the distorted-mesh
    /// variants of the verification suites. Boundary vertices stay put; so do the geometry
    /// nodes of boundary edges, where the mesh has its own, and the others move by `map`.
    pub fn perturb_interior(&mut self, map: impl Fn([f64; 2]) -> [f64; 2]) {
        let mut on_boundary = vec![false; self.vertices.len()];
        for (e, b) in self.edge_boundary.iter().enumerate() {
            if b.is_some() {
                on_boundary[self.edges[e][0]] = true;
                on_boundary[self.edges[e][1]] = true;
            }
        }
        for (v, p) in self.vertices.iter_mut().enumerate() {
            if !on_boundary[v] {
                *p = map(*p);
            }
        }
        if let Some(g) = &mut self.geometry_nodes {
            for (e, p) in g.edge.iter_mut().enumerate() {
                if self.edge_boundary[e].is_none() {
                    *p = map(*p);
                }
            }
            for p in &mut g.centre {
                *p = map(*p);
            }
        }
    }

    /// The smoothly distorted unit square used by the MMS suites: interior vertices of the
    /// level-L mesh moved by x += 0.05 s + 0.015 t, y += −0.04 s + 0.02 t with
    /// s = sin(2πx) sin(2πy), t = sin(πx) sin(3πy)
    /// (a smooth, injective map; the cells become general, non-affine quadrilaterals).
    pub fn distorted_unit_square(level: usize) -> Self {
        let mut m = Self::unit_square(level);
        use std::f64::consts::PI;
        m.perturb_interior(|[x, y]| {
            let s = (2.0 * PI * x).sin() * (2.0 * PI * y).sin();
            let t = (PI * x).sin() * (3.0 * PI * y).sin();
            [x + 0.05 * s + 0.015 * t, y - 0.04 * s + 0.02 * t]
        });
        m
    }

    /// A unit square of trapezoids at level L, after the trapezoidal meshes of Arnold, Boffi
    /// & Falk (2002, Math. Comp. 71): N = 2^L columns of width h = 1/N; vertex (i, j) at
    /// x = i h, y = (j + a (−1)^(i+j)) h for the interior rows 0 < j < N, a =
    /// [`TRAPEZOID_ZIGZAG`], the bottom and top rows straight. Every cell has two vertical
    /// (parallel) sides, of lengths (1 ∓ 2a) h in the interior rows and (1 ∓ a) h in the
    /// first and last, and two non-parallel ones: a trapezoid, not a parallelogram, of the
    /// same shapes at every level. It is built directly per level on purpose: midpoint
    /// refinement of a coarse mesh (as `distorted_unit_square`, a smooth map of a uniform
    /// grid) makes the cells parallelograms up to O(h²), on which the mapped and the
    /// non-parametric P1disc pressure coincide asymptotically.
    pub fn trapezoidal_unit_square(level: usize) -> Self {
        let n = 1usize << level;
        let h = 1.0 / n as f64;
        let a = TRAPEZOID_ZIGZAG;
        let mut vertices = Vec::with_capacity((n + 1) * (n + 1));
        for j in 0..=n {
            for i in 0..=n {
                let shift = if j == 0 || j == n {
                    0.0
                } else if (i + j) % 2 == 0 {
                    a
                } else {
                    -a
                };
                vertices.push([i as f64 * h, (j as f64 + shift) * h]);
            }
        }
        let mut m = Self::rectangle([0.0, 1.0], [0.0, 1.0], n, n);
        // same numbering as `rectangle`: only the vertex positions differ
        m.vertices = vertices;
        m
    }

    /// Largest cell diameter (longest diagonal), the h of the convergence tables.
    pub fn h_max(&self) -> f64 {
        self.cells
            .iter()
            .map(|c| {
                let d = |a: usize, b: usize| {
                    let (p, q) = (self.vertices[a], self.vertices[b]);
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
                };
                d(c[0], c[2]).max(d(c[1], c[3]))
            })
            .fold(0.0, f64::max)
    }
}

/// ½ Σ edge midpoints − ¼ Σ vertices of Q2 geometry nodes `g`: the centre of the
/// transfinite (Gordon–Hall) map of the cell's edges.
fn gordon_hall_centre(g: &[[f64; 2]; 9]) -> [f64; 2] {
    let mut x = [0.0; 2];
    for d in 0..2 {
        x[d] = 0.5 * (g[4][d] + g[5][d] + g[6][d] + g[7][d])
            - 0.25 * (g[0][d] + g[1][d] + g[2][d] + g[3][d]);
    }
    x
}

fn edge_key(a: usize, b: usize) -> [usize; 2] {
    if a < b {
        [a, b]
    } else {
        [b, a]
    }
}

/// Signed area of a quadrilateral (shoelace), positive for counter-clockwise vertices.
pub fn signed_area(p: &[[f64; 2]; 4]) -> f64 {
    let mut a = 0.0;
    for k in 0..4 {
        let (q, r) = (p[k], p[(k + 1) % 4]);
        a += q[0] * r[1] - r[0] * q[1];
    }
    0.5 * a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_square_levels_have_the_expected_counts() {
        for level in 0..5 {
            let m = QuadMesh::unit_square(level);
            let n = 1usize << level;
            assert_eq!(m.n_cells(), n * n);
            assert_eq!(m.vertices.len(), (n + 1) * (n + 1));
            assert_eq!(m.edges.len(), 2 * n * (n + 1));
            let area: f64 = m
                .cells
                .iter()
                .map(|c| signed_area(&c.map(|v| m.vertices[v])))
                .sum();
            assert!((area - 1.0).abs() < 1e-14);
            assert!((m.h_max() - 2f64.sqrt() / n as f64).abs() < 1e-14);
        }
    }

    #[test]
    fn refined_interior_nodes_follow_the_transfinite_map_of_curved_coarse_cells() {
        // One layer of 8 annulus sectors: both edges of each coarse cell are arcs, and its
        // Gordon–Hall map is then exactly polar, so after refinement every vertex lies on
        // one of the circles r = r_i + k (r_o − r_i)/2^L at one of the angles 2πj/(8·2^L).
        // Recursive chord midpoints would leave the interior circles as polygons.
        let (ri, ro, levels) = (0.3, 0.5, 3);
        let coarse = crate::fem::coarse_meshes::annulus(ri, ro, 8, 1).unwrap();
        let fine = coarse.refined(levels);
        let n = 1 << levels;
        for p in &fine.vertices {
            let r = p[0].hypot(p[1]);
            let k = (r - ri) / (ro - ri) * n as f64;
            assert!((k - k.round()).abs() < 1e-12, "radius {r} off the circles");
            let j = p[1].atan2(p[0]) / (2.0 * std::f64::consts::PI) * (8 * n) as f64;
            assert!((j - j.round()).abs() < 1e-11, "angle off the rays at {p:?}");
        }
        // coarse cells without a curved edge keep the plain midpoint refinement: on the DFG
        // channel, the vertices of fine cells far from the cylinder are those of `refine`
        let channel = crate::fem::coarse_meshes::dfg_channel().unwrap();
        let (transfinite, plain) = (channel.refined(2), channel.refine().refine());
        let dist = |v: usize| {
            let (a, b) = (transfinite.vertices[v], plain.vertices[v]);
            (a[0] - b[0]).hypot(a[1] - b[1])
        };
        let mut moved = 0;
        for (f, cell) in transfinite.cells.iter().enumerate() {
            let c = f >> 4;
            if (0..4).any(|k| channel.edge_is_curved(c, k)) {
                moved += cell.iter().filter(|&&v| dist(v) > 1e-12).count();
            } else {
                for &v in cell {
                    assert!(dist(v) < 1e-15, "vertex {v} of straight cell {f} moved");
                }
            }
        }
        // … and inside the ring cells the transfinite map does move nodes
        assert!(moved > 0);
    }

    #[test]
    fn refinement_works_from_an_unstructured_coarse_mesh() {
        // A non-rectangular coarse mesh: three quads around one interior vertex (3), one of
        // them given with a bad vertex order first, which must be rejected.
        let v = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.3, 0.8],
            [0.5, 0.5],
            [0.9, 1.5],
            [-0.1, 1.2],
            [-0.4, 0.5],
        ];
        let parts = vec![BoundaryPart {
            name: "wall".into(),
            curve: Curve::Straight,
        }];
        let bad = vec![[0, 1, 2, 3], [3, 2, 4, 5], [6, 5, 3, 0]];
        assert!(matches!(
            QuadMesh::new(v.clone(), bad, parts.clone(), &[]),
            Err(MeshError::Orientation { cell: 2, .. })
        ));
        let cells = vec![[0, 1, 2, 3], [3, 2, 4, 5], [6, 0, 3, 5]];
        let bnd = [
            ([0, 1], 0),
            ([1, 2], 0),
            ([2, 4], 0),
            ([4, 5], 0),
            ([5, 6], 0),
            ([6, 0], 0),
        ];
        let coarse = QuadMesh::new(v, cells, parts, &bnd).expect("valid coarse mesh");
        let area0: f64 = coarse
            .cells
            .iter()
            .map(|c| signed_area(&c.map(|v| coarse.vertices[v])))
            .sum();
        let fine = coarse.refined(2);
        assert_eq!(fine.n_cells(), 3 * 16);
        let area: f64 = fine
            .cells
            .iter()
            .map(|c| signed_area(&c.map(|v| fine.vertices[v])))
            .sum();
        assert!((area - area0).abs() < 1e-13);
        let n_bnd = fine.edge_boundary.iter().filter(|b| b.is_some()).count();
        assert_eq!(n_bnd, 6 * 4);
    }

    #[test]
    fn curved_boundary_nodes_are_projected_onto_the_circle() {
        // An annulus quarter: one cell, inner radius 1, outer radius 2.
        let v = vec![[1.0, 0.0], [2.0, 0.0], [0.0, 2.0], [0.0, 1.0]];
        let parts = vec![
            BoundaryPart {
                name: "straight".into(),
                curve: Curve::Straight,
            },
            BoundaryPart {
                name: "outer".into(),
                curve: Curve::Circle {
                    centre: [0.0, 0.0],
                    radius: 2.0,
                },
            },
            BoundaryPart {
                name: "inner".into(),
                curve: Curve::Circle {
                    centre: [0.0, 0.0],
                    radius: 1.0,
                },
            },
        ];
        let bnd = [([0, 1], 0), ([1, 2], 1), ([2, 3], 0), ([3, 0], 2)];
        let m = QuadMesh::new(v, vec![[0, 1, 2, 3]], parts, &bnd)
            .unwrap()
            .refined(3);
        for (e, b) in m.edge_boundary.iter().enumerate() {
            let r_expect = match b {
                Some(1) => 2.0,
                Some(2) => 1.0,
                _ => continue,
            };
            for p in [
                m.vertices[m.edges[e][0]],
                m.vertices[m.edges[e][1]],
                m.edge_midpoint(e),
            ] {
                let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
                assert!((r - r_expect).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn trapezoidal_mesh_stays_non_affine_with_a_fixed_shape_at_every_level() {
        // parallelogram defect |p0 + p2 − p1 − p3| / h: 4a in the interior rows, 2a in the
        // first and last, at every level (a smooth distortion's defect falls like h)
        let a = TRAPEZOID_ZIGZAG;
        for level in 1..=5 {
            let m = QuadMesh::trapezoidal_unit_square(level);
            let n = 1usize << level;
            let h = 1.0 / n as f64;
            assert_eq!(m.n_cells(), n * n);
            let mut area = 0.0;
            for (c, cell) in m.cells.iter().enumerate() {
                let p = cell.map(|v| m.vertices[v]);
                let cell_area = signed_area(&p);
                assert!(cell_area > 0.0);
                area += cell_area;
                // two vertical sides: v1v2 and v3v0
                assert_eq!(p[1][0], p[2][0]);
                assert_eq!(p[3][0], p[0][0]);
                let defect = (p[0][0] + p[2][0] - p[1][0] - p[3][0])
                    .hypot(p[0][1] + p[2][1] - p[1][1] - p[3][1])
                    / h;
                let row = c / n;
                let expect = if row == 0 || row == n - 1 {
                    2.0 * a
                } else {
                    4.0 * a
                };
                assert!(
                    (defect - expect).abs() < 1e-12,
                    "level {level} cell {c}: defect {defect}, expected {expect}"
                );
            }
            assert!((area - 1.0).abs() < 1e-13);
            let names: Vec<&str> = m.boundary_parts.iter().map(|p| p.name.as_str()).collect();
            assert_eq!(names, ["bottom", "right", "top", "left"]);
        }
    }

    #[test]
    fn distorted_mesh_is_valid_and_non_affine() {
        let m = QuadMesh::distorted_unit_square(3);
        let mut non_parallelograms = 0;
        for c in &m.cells {
            let p = c.map(|v| m.vertices[v]);
            assert!(signed_area(&p) > 0.0);
            // a parallelogram has p0 + p2 = p1 + p3
            let d = (p[0][0] + p[2][0] - p[1][0] - p[3][0]).abs()
                + (p[0][1] + p[2][1] - p[1][1] - p[3][1]).abs();
            if d > 1e-6 {
                non_parallelograms += 1;
            }
        }
        assert!(non_parallelograms > m.n_cells() / 2);
    }
}
