//! Periodic boundaries: two boundary parts whose Q2 nodes are identified, so that every
//! field (u, p, B, φ) is periodic between them.
//!
//! The identification lives in the dof map ([`crate::fem::dofmap::DofMap`]): the nodes of the
//! second part are matched by position with those of the first shifted by one translation,
//! and each matched pair becomes one global Q2 node. Assembly, constraints, both LU back ends
//! and every model then see periodic unknowns without any special case (the cells on both
//! sides simply share the dofs). P1disc is cell-local and needs nothing.
//!
//! Node numbering: the mesh's natural Q2 numbering (vertices, then one node per edge, then
//! one per cell centre) with every class of identified nodes collapsed onto its member of
//! smallest natural index, in natural order. A mesh without periodic pairs keeps its natural
//! numbering exactly.
//!
//! The translation is the difference of the centroids of the two parts' Q2 nodes, so a pair
//! of matching parts needs no further data; a pair that is not a translate of each other
//! (different counts, or a node without a partner within the tolerance) is an error that
//! names both parts and the first node that failed.

pub use crate::fem::mesh::PeriodicPair;
use crate::fem::mesh::QuadMesh;

/// Node positions match when they differ by at most this times the diameter of the mesh's
/// bounding box: far above the round-off of refined midpoints (1e-15), far below any
/// mesh size that fits into memory.
pub const MATCH_TOLERANCE: f64 = 1e-9;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PeriodicError {
    #[error("the mesh has no boundary part \"{name}\"; it has: {available}")]
    UnknownPart { name: String, available: String },
    #[error("a part cannot be periodic with itself (\"{0}\")")]
    SamePart(String),
    #[error("boundary part \"{0}\" is already in a periodic pair")]
    AlreadyPeriodic(String),
    #[error("parts \"{a}\" and \"{b}\" cannot be matched: {na} and {nb} Q2 nodes")]
    Count {
        a: String,
        b: String,
        na: usize,
        nb: usize,
    },
    #[error(
        "the node ({x:.6}, {y:.6}) of part \"{b}\" has no partner on part \"{a}\" at ({tx:.6}, {ty:.6}) (nearest {distance:.3e} away, tolerance {tol:.1e})"
    )]
    NoPartner {
        a: String,
        b: String,
        x: f64,
        y: f64,
        tx: f64,
        ty: f64,
        distance: f64,
        tol: f64,
    },
}

/// The Q2 node coordinates in natural numbering (vertices, edge midpoints, cell centres).
pub fn natural_q2_coords(mesh: &QuadMesh) -> Vec<[f64; 2]> {
    let mut coords = mesh.vertices.clone();
    coords.extend((0..mesh.edges.len()).map(|e| mesh.edge_midpoint(e)));
    coords.extend((0..mesh.n_cells()).map(|c| mesh.cell_geometry(c)[8]));
    coords
}

/// The Q2 nodes (natural numbering) on boundary part `part`: the vertices and midpoints of
/// its edges, sorted.
pub fn natural_boundary_nodes(mesh: &QuadMesh, part: usize) -> Vec<usize> {
    let nv = mesh.vertices.len();
    let mut nodes = Vec::new();
    for (e, b) in mesh.edge_boundary.iter().enumerate() {
        if *b == Some(part) {
            nodes.extend_from_slice(&mesh.edges[e]);
            nodes.push(nv + e);
        }
    }
    nodes.sort_unstable();
    nodes.dedup();
    nodes
}

fn bounding_diameter(coords: &[[f64; 2]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in coords {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    (hi[0] - lo[0]).hypot(hi[1] - lo[1])
}

/// The translation that maps part `a` onto part `b`: the difference of their nodes'
/// centroids.
pub fn translation_between(mesh: &QuadMesh, a: usize, b: usize) -> [f64; 2] {
    let coords = natural_q2_coords(mesh);
    let centroid = |part: usize| {
        let nodes = natural_boundary_nodes(mesh, part);
        let n = nodes.len().max(1) as f64;
        let mut c = [0.0; 2];
        for &k in &nodes {
            c[0] += coords[k][0] / n;
            c[1] += coords[k][1] / n;
        }
        c
    };
    let (ca, cb) = (centroid(a), centroid(b));
    [cb[0] - ca[0], cb[1] - ca[1]]
}

/// The matched nodes of one pair, (node on `parts[1]`, node on `parts[0]`) in natural
/// numbering. Brute-force nearest search: a part has O(2^L) nodes, so O(n²) is a few
/// hundred thousand distance evaluations at the finest level that fits into memory.
pub fn match_pair(
    mesh: &QuadMesh,
    coords: &[[f64; 2]],
    pair: &PeriodicPair,
) -> Result<Vec<(usize, usize)>, PeriodicError> {
    let [a, b] = pair.parts;
    let name = |p: usize| mesh.boundary_parts[p].name.clone();
    let (na, nb) = (
        natural_boundary_nodes(mesh, a),
        natural_boundary_nodes(mesh, b),
    );
    if na.len() != nb.len() {
        return Err(PeriodicError::Count {
            a: name(a),
            b: name(b),
            na: na.len(),
            nb: nb.len(),
        });
    }
    let tol = MATCH_TOLERANCE * bounding_diameter(coords);
    let t = pair.translation;
    let mut taken = vec![false; na.len()];
    let mut out = Vec::with_capacity(nb.len());
    for &k in &nb {
        let p = coords[k];
        let target = [p[0] - t[0], p[1] - t[1]];
        let (mut best, mut dist) = (usize::MAX, f64::INFINITY);
        for (i, &m) in na.iter().enumerate() {
            let d = (coords[m][0] - target[0]).hypot(coords[m][1] - target[1]);
            if d < dist {
                (best, dist) = (i, d);
            }
        }
        if dist > tol || taken[best] {
            return Err(PeriodicError::NoPartner {
                a: name(a),
                b: name(b),
                x: p[0],
                y: p[1],
                tx: target[0],
                ty: target[1],
                distance: dist,
                tol,
            });
        }
        taken[best] = true;
        out.push((k, na[best]));
    }
    Ok(out)
}

/// The identification of a mesh's Q2 nodes by its periodic pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeIdentification {
    /// For each node in natural numbering, its global Q2 node.
    pub node_of: Vec<usize>,
    /// Number of global Q2 nodes.
    pub n_nodes: usize,
}

/// The identification of `mesh`'s Q2 nodes by all its periodic pairs (union–find, so that
/// two pairs, in x and in y, identify the four corners into one node); None without pairs.
pub fn identify_nodes(mesh: &QuadMesh) -> Result<Option<NodeIdentification>, PeriodicError> {
    if mesh.periodic.is_empty() {
        return Ok(None);
    }
    let coords = natural_q2_coords(mesh);
    let n = coords.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut k: usize) -> usize {
        while parent[k] != k {
            parent[k] = parent[parent[k]];
            k = parent[k];
        }
        k
    }
    for pair in &mesh.periodic {
        for (k, m) in match_pair(mesh, &coords, pair)? {
            let (rk, rm) = (root(&mut parent, k), root(&mut parent, m));
            // the smaller natural index represents the class
            let (lo, hi) = (rk.min(rm), rk.max(rm));
            parent[hi] = lo;
        }
    }
    let mut node_of = vec![usize::MAX; n];
    let mut n_nodes = 0;
    for k in 0..n {
        let r = root(&mut parent, k);
        if r == k {
            node_of[k] = n_nodes;
            n_nodes += 1;
        } else {
            // r < k: numbered already
            node_of[k] = node_of[r];
        }
    }
    Ok(Some(NodeIdentification { node_of, n_nodes }))
}

impl QuadMesh {
    /// Makes boundary parts `a` and `b` periodic (every field equal on both, by the
    /// translation that maps `a` onto `b`); checked here, node by node, at this level.
    /// Refinement keeps the pair; a refined mesh is checked by [`QuadMesh::check_periodic`].
    pub fn set_periodic(&mut self, a: &str, b: &str) -> Result<(), PeriodicError> {
        let index = |name: &str| {
            self.boundary_part(name)
                .ok_or_else(|| PeriodicError::UnknownPart {
                    name: name.to_string(),
                    available: self
                        .boundary_parts
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })
        };
        let (ia, ib) = (index(a)?, index(b)?);
        if ia == ib {
            return Err(PeriodicError::SamePart(a.to_string()));
        }
        for (name, i) in [(a, ia), (b, ib)] {
            if self.is_periodic_part(i) {
                return Err(PeriodicError::AlreadyPeriodic(name.to_string()));
            }
        }
        let pair = PeriodicPair {
            parts: [ia, ib],
            translation: translation_between(self, ia, ib),
        };
        self.periodic.push(pair);
        if let Err(e) = identify_nodes(self) {
            self.periodic.pop();
            return Err(e);
        }
        Ok(())
    }

    /// Whether boundary part `part` is one side of a periodic pair (it then has no
    /// boundary condition: it is not a boundary of the periodic domain).
    pub fn is_periodic_part(&self, part: usize) -> bool {
        self.periodic.iter().any(|p| p.parts.contains(&part))
    }

    /// Checks that the periodic pairs still match node by node (after refinement).
    pub fn check_periodic(&self) -> Result<(), PeriodicError> {
        identify_nodes(self).map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn left_and_right_of_a_rectangle_are_identified_at_every_level() {
        let mut m = QuadMesh::rectangle([0.0, 2.0], [0.0, 1.0], 2, 1);
        m.set_periodic("left", "right").unwrap();
        assert_eq!(m.periodic[0].translation, [2.0, 0.0]);
        for level in 0..4 {
            let f = m.refined(level);
            let id = identify_nodes(&f).unwrap().unwrap();
            let side = 2usize.pow(level as u32 + 1) + 1; // Q2 nodes on one side
            assert_eq!(id.node_of.len() - id.n_nodes, side, "level {level}");
        }
    }

    #[test]
    fn x_and_y_pairs_identify_the_four_corners_into_one_node() {
        let mut m = QuadMesh::rectangle([0.0, 1.0], [0.0, 1.0], 2, 2);
        m.set_periodic("left", "right").unwrap();
        m.set_periodic("bottom", "top").unwrap();
        let id = identify_nodes(&m).unwrap().unwrap();
        // a 5 × 5 Q2 grid on the torus has 4 × 4 nodes
        assert_eq!(id.n_nodes, 16);
        let corners: Vec<usize> = (0..m.vertices.len())
            .filter(|&v| {
                let p = m.vertices[v];
                (p[0] == 0.0 || p[0] == 1.0) && (p[1] == 0.0 || p[1] == 1.0)
            })
            .map(|v| id.node_of[v])
            .collect();
        assert!(corners.iter().all(|&c| c == corners[0]), "{corners:?}");
    }

    #[test]
    fn parts_that_do_not_match_are_rejected_with_the_first_node() {
        // left and bottom are not translates of each other
        let mut m = QuadMesh::rectangle([0.0, 2.0], [0.0, 1.0], 2, 1);
        let e = m.set_periodic("left", "bottom").unwrap_err();
        assert!(matches!(e, PeriodicError::Count { .. }), "{e}");
        // same counts, shifted nodes: a distorted right side
        let mut m = QuadMesh::rectangle([0.0, 1.0], [0.0, 1.0], 1, 2);
        for v in &mut m.vertices {
            if v[0] == 1.0 && v[1] == 0.5 {
                v[1] = 0.6;
            }
        }
        let e = m.set_periodic("left", "right").unwrap_err();
        assert!(e.to_string().contains("has no partner"), "{e}");
        assert!(m.periodic.is_empty());
        assert!(matches!(
            m.set_periodic("left", "nowhere"),
            Err(PeriodicError::UnknownPart { .. })
        ));
    }
}
