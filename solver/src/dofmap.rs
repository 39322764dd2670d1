//! Degrees of freedom: which global unknown each local basis function of each cell is.
//!
//! A scene declares its fields (u₁, u₂, p, later B₁₁, B₁₂, B₂₂, φ) and only those get dofs
//! ("model no more than a scene needs", SPEC §2). Global layout: field after field, each
//! field contiguous, so that `NDOF = 6·N_Q2 + 3·NEL` for the full model (thesis Table 4.1).
//!
//! Q2 node numbering on a mesh: vertices first, then one node per edge, then one per cell
//! centre. The Q2 nodes are exactly the vertices of the once-refined mesh.

use crate::mesh::QuadMesh;

/// The finite element a field lives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// Conforming biquadratic, 9 nodes per cell, shared between cells.
    Q2,
    /// Discontinuous non-parametric P1, 3 dofs per cell.
    P1Disc,
}

impl FieldKind {
    pub fn local_len(self) -> usize {
        match self {
            FieldKind::Q2 => 9,
            FieldKind::P1Disc => 3,
        }
    }
}

/// One field of the unknown vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub kind: FieldKind,
    /// First global dof of the field.
    pub offset: usize,
    /// Number of global dofs of the field.
    pub len: usize,
    /// First local dof of the field in a cell's local vector.
    pub local_offset: usize,
}

/// The dof map of a mesh for a list of fields.
#[derive(Debug, Clone)]
pub struct DofMap {
    pub fields: Vec<Field>,
    pub n_dofs: usize,
    pub n_cells: usize,
    pub n_q2_nodes: usize,
    /// For each cell, its 9 Q2 nodes in local order (element::Q2_NODES).
    pub cell_q2_nodes: Vec<[usize; 9]>,
    /// Coordinates of the Q2 nodes (vertices, projected edge midpoints, blended centres).
    pub q2_coords: Vec<[f64; 2]>,
    local_len: usize,
}

impl DofMap {
    pub fn new(mesh: &QuadMesh, fields: &[(&str, FieldKind)]) -> Self {
        let nv = mesh.vertices.len();
        let ne = mesh.edges.len();
        let nc = mesh.n_cells();
        let n_q2_nodes = nv + ne + nc;
        let mut cell_q2_nodes = Vec::with_capacity(nc);
        for c in 0..nc {
            let cell = mesh.cells[c];
            let e = mesh.cell_edges[c];
            cell_q2_nodes.push([
                cell[0],
                cell[1],
                cell[2],
                cell[3],
                nv + e[0],
                nv + e[1],
                nv + e[2],
                nv + e[3],
                nv + ne + c,
            ]);
        }
        let mut q2_coords = mesh.vertices.clone();
        q2_coords.extend((0..ne).map(|e| mesh.edge_midpoint(e)));
        q2_coords.extend((0..nc).map(|c| mesh.cell_geometry(c)[8]));

        let mut out = Vec::new();
        let (mut offset, mut local_offset) = (0, 0);
        for (name, kind) in fields {
            let len = match kind {
                FieldKind::Q2 => n_q2_nodes,
                FieldKind::P1Disc => 3 * nc,
            };
            out.push(Field {
                name: name.to_string(),
                kind: *kind,
                offset,
                len,
                local_offset,
            });
            offset += len;
            local_offset += kind.local_len();
        }
        Self {
            fields: out,
            n_dofs: offset,
            n_cells: nc,
            n_q2_nodes,
            cell_q2_nodes,
            q2_coords,
            local_len: local_offset,
        }
    }

    /// Number of local dofs per cell (sum over fields).
    pub fn local_len(&self) -> usize {
        self.local_len
    }

    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// Global dofs of cell `c`, field after field, written into `out` (len = local_len()).
    pub fn cell_dofs(&self, c: usize, out: &mut [usize]) {
        for f in &self.fields {
            match f.kind {
                FieldKind::Q2 => {
                    for (k, &node) in self.cell_q2_nodes[c].iter().enumerate() {
                        out[f.local_offset + k] = f.offset + node;
                    }
                }
                FieldKind::P1Disc => {
                    for k in 0..3 {
                        out[f.local_offset + k] = f.offset + 3 * c + k;
                    }
                }
            }
        }
    }

    /// Q2 nodes on boundary part `part` (vertices and edge midpoints of its edges).
    pub fn boundary_q2_nodes(&self, mesh: &QuadMesh, part: usize) -> Vec<usize> {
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
}

impl DofMap {
    /// The cell-interior dofs (the Q2 centre node of every Q2 field) and the rest of each
    /// cell's dofs, for static condensation (`linsolve::condensation`).
    pub fn cell_blocks(&self) -> crate::linsolve::condensation::CellBlocks {
        use crate::element::Q2_CENTRE;
        let q2_fields: Vec<&Field> = self
            .fields
            .iter()
            .filter(|f| f.kind == FieldKind::Q2)
            .collect();
        let ni = q2_fields.len();
        let ne = self.local_len - ni;
        let mut interior = Vec::with_capacity(self.n_cells * ni);
        let mut exterior = Vec::with_capacity(self.n_cells * ne);
        let mut local = vec![0; self.local_len];
        for c in 0..self.n_cells {
            self.cell_dofs(c, &mut local);
            for f in &self.fields {
                for k in 0..f.kind.local_len() {
                    let g = local[f.local_offset + k];
                    if f.kind == FieldKind::Q2 && k == Q2_CENTRE {
                        interior.push(g);
                    } else {
                        exterior.push(g);
                    }
                }
            }
        }
        crate::linsolve::condensation::CellBlocks {
            n_interior: ni,
            n_exterior: ne,
            interior,
            exterior,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stokes_dof_counts_match_the_issue_figures() {
        // Q2/P1disc Stokes on the unit square: level 6 → 45,570, level 7 → 181,250 (issue #2).
        for (level, expect) in [(6, 45_570), (7, 181_250)] {
            let m = QuadMesh::unit_square(level);
            let d = DofMap::new(
                &m,
                &[
                    ("u1", FieldKind::Q2),
                    ("u2", FieldKind::Q2),
                    ("p", FieldKind::P1Disc),
                ],
            );
            assert_eq!(d.n_dofs, expect);
            assert_eq!(d.local_len(), 21);
        }
    }

    #[test]
    fn q2_node_coordinates_are_the_refined_mesh_vertices() {
        let m = QuadMesh::unit_square(2);
        let d = DofMap::new(&m, &[("phi", FieldKind::Q2)]);
        let fine = m.refine();
        assert_eq!(d.n_q2_nodes, fine.vertices.len());
        let mut a: Vec<(i64, i64)> = d
            .q2_coords
            .iter()
            .map(|p| ((p[0] * 1e9).round() as i64, (p[1] * 1e9).round() as i64))
            .collect();
        let mut b: Vec<(i64, i64)> = fine
            .vertices
            .iter()
            .map(|p| ((p[0] * 1e9).round() as i64, (p[1] * 1e9).round() as i64))
            .collect();
        a.sort();
        b.sort();
        assert_eq!(a, b);
    }
}
