//! Degrees of freedom: which global unknown each local basis function of each cell is.
//!
//! A model's unknowns are a [`FieldSet`], decided in one place from the model (u₁, u₂, p for
//! flow; + B₁₁, B₁₂, B₂₂ for the elastic solid; + φ when the level set is part of the
//! Newton system; φ alone for pure transport), and only those get dofs ("model no more than
//! a scene needs", SPEC §2). The dof map, the kernels' local layout ([`LocalLayout`]), the
//! constraints and every output address the fields by [`Field`], never by position.
//! Global layout: field after field, each field contiguous, so that `NDOF = 6·N_Q2 + 3·NEL`
//! for the full model (thesis Table 4.1).
//!
//! Q2 node numbering on a mesh: vertices first, then one node per edge, then one per cell
//! centre. The Q2 nodes are exactly the vertices of the once-refined mesh.

use crate::fem::mesh::QuadMesh;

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

/// One unknown field of the model (SPEC §1): the velocity components, the pressure, the
/// components of the left Cauchy–Green tensor B and the level set φ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Field {
    U1,
    U2,
    P,
    B11,
    B12,
    B22,
    Phi,
}

impl Field {
    pub const ALL: [Field; 7] = [
        Field::U1,
        Field::U2,
        Field::P,
        Field::B11,
        Field::B12,
        Field::B22,
        Field::Phi,
    ];

    /// The name used in outputs, probes and scene files.
    pub const fn name(self) -> &'static str {
        match self {
            Field::U1 => "u1",
            Field::U2 => "u2",
            Field::P => "p",
            Field::B11 => "B11",
            Field::B12 => "B12",
            Field::B22 => "B22",
            Field::Phi => "phi",
        }
    }

    pub fn from_name(name: &str) -> Option<Field> {
        Field::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The element: P1disc for the pressure, Q2 for everything else (SPEC §2).
    pub const fn kind(self) -> FieldKind {
        match self {
            Field::P => FieldKind::P1Disc,
            _ => FieldKind::Q2,
        }
    }

    /// Position in [`Field::ALL`], for tables indexed by field.
    const fn index(self) -> usize {
        self as usize
    }
}

/// The velocity components.
pub const VELOCITY: [Field; 2] = [Field::U1, Field::U2];
/// The components of the symmetric tensor B: (1,1), (1,2), (2,2).
pub const TENSOR_B: [Field; 3] = [Field::B11, Field::B12, Field::B22];

/// The unknown fields of a model in the order of its unknown vector.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldSet {
    fields: Vec<Field>,
}

impl FieldSet {
    /// Any set of distinct fields, in this order.
    pub fn new(fields: &[Field]) -> Self {
        let mut seen = [false; 7];
        for f in fields {
            assert!(!seen[f.index()], "field {} given twice", f.name());
            seen[f.index()] = true;
        }
        Self {
            fields: fields.to_vec(),
        }
    }

    /// Incompressible flow: u₁, u₂ (Q2), p (P1disc).
    pub fn flow() -> Self {
        Self::new(&[Field::U1, Field::U2, Field::P])
    }

    /// The fluid–elastic model: flow and B; with `phi` the level set too (when it is an
    /// unknown of the same Newton system).
    pub fn fluid_solid(phi: bool) -> Self {
        let mut f = vec![
            Field::U1,
            Field::U2,
            Field::P,
            Field::B11,
            Field::B12,
            Field::B22,
        ];
        if phi {
            f.push(Field::Phi);
        }
        Self::new(&f)
    }

    /// The level set alone (a transport problem with a given velocity).
    pub fn level_set() -> Self {
        Self::new(&[Field::Phi])
    }

    pub fn fields(&self) -> &[Field] {
        &self.fields
    }

    pub fn contains(&self, f: Field) -> bool {
        self.fields.contains(&f)
    }

    /// Where each field sits in a cell's local vector.
    pub fn layout(&self) -> LocalLayout {
        let mut offsets = [None; 7];
        let mut len = 0;
        for f in &self.fields {
            offsets[f.index()] = Some(len);
            len += f.kind().local_len();
        }
        LocalLayout { offsets, len }
    }
}

/// The first local index of each field in a cell's local vector (field after field, in the
/// order of the [`FieldSet`]): what a cell kernel reads its unknowns by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LocalLayout {
    offsets: [Option<usize>; 7],
    len: usize,
}

impl LocalLayout {
    /// The first local index of `f`, if the model has it.
    pub fn get(&self, f: Field) -> Option<usize> {
        self.offsets[f.index()]
    }

    /// The first local index of `f`; panics when the model has no such field (a kernel
    /// built for a model without it is a programming error).
    pub fn of(&self, f: Field) -> usize {
        self.get(f)
            .unwrap_or_else(|| panic!("the local layout has no field {}", f.name()))
    }

    /// Local unknowns per cell.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// The global dofs of one field of the unknown vector.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldDofs {
    pub field: Field,
    pub name: &'static str,
    pub kind: FieldKind,
    /// First global dof of the field.
    pub offset: usize,
    /// Number of global dofs of the field.
    pub len: usize,
    /// First local dof of the field in a cell's local vector.
    pub local_offset: usize,
}

impl FieldDofs {
    /// The global dofs of the field.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.len
    }
}

/// The dof map of a mesh for a set of fields.
#[derive(Debug, Clone)]
pub struct DofMap {
    pub fields: Vec<FieldDofs>,
    pub field_set: FieldSet,
    pub n_dofs: usize,
    pub n_cells: usize,
    pub n_q2_nodes: usize,
    /// For each cell, its 9 Q2 nodes in local order (element::Q2_NODES).
    pub cell_q2_nodes: Vec<[usize; 9]>,
    /// Coordinates of the Q2 nodes (vertices, projected edge midpoints, blended centres);
    /// an identified periodic node has those of its representative (one side). Geometry
    /// of a cell is `QuadMesh::cell_geometry`, never these.
    pub q2_coords: Vec<[f64; 2]>,
    /// The mesh's natural Q2 nodes where periodic pairs identify some (None: the natural
    /// numbering is the dof numbering).
    pub periodic: Option<PeriodicNodes>,
    local_len: usize,
}

/// The natural (geometric) Q2 nodes of a mesh with periodic pairs: both sides of a pair,
/// each at its own position, with the global node each one is. What output on the mesh
/// (VTK) needs: every cell drawn where it is.
#[derive(Debug, Clone)]
pub struct PeriodicNodes {
    /// Global Q2 node of each natural node.
    pub node_of: Vec<usize>,
    /// Position of each natural node.
    pub coords: Vec<[f64; 2]>,
    /// Each cell's 9 natural nodes in local order.
    pub cell_nodes: Vec<[usize; 9]>,
}

impl DofMap {
    /// The dof map of `fields` on `mesh`; with the mesh's periodic pairs identified
    /// (`fem::periodic`). Panics when a periodic pair no longer matches, which
    /// [`QuadMesh::set_periodic`] and [`QuadMesh::check_periodic`] report as errors first.
    pub fn new(mesh: &QuadMesh, fields: &FieldSet) -> Self {
        let nv = mesh.vertices.len();
        let ne = mesh.edges.len();
        let nc = mesh.n_cells();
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
        let mut q2_coords = crate::fem::periodic::natural_q2_coords(mesh);
        let mut n_q2_nodes = nv + ne + nc;
        let identification = crate::fem::periodic::identify_nodes(mesh)
            .unwrap_or_else(|e| panic!("{e} (check the mesh with QuadMesh::check_periodic)"));
        let periodic = identification.map(|id| {
            let natural = PeriodicNodes {
                node_of: id.node_of,
                coords: q2_coords.clone(),
                cell_nodes: cell_q2_nodes.clone(),
            };
            // each class of identified nodes takes the coordinates of its representative
            // (the member of smallest natural index, numbered first)
            let mut coords = vec![[f64::NAN; 2]; id.n_nodes];
            for (k, &node) in natural.node_of.iter().enumerate().rev() {
                coords[node] = natural.coords[k];
            }
            q2_coords = coords;
            for nodes in &mut cell_q2_nodes {
                for n in nodes.iter_mut() {
                    *n = natural.node_of[*n];
                }
            }
            n_q2_nodes = id.n_nodes;
            natural
        });

        let mut out = Vec::new();
        let (mut offset, mut local_offset) = (0, 0);
        for &field in fields.fields() {
            let kind = field.kind();
            let len = match kind {
                FieldKind::Q2 => n_q2_nodes,
                FieldKind::P1Disc => 3 * nc,
            };
            out.push(FieldDofs {
                field,
                name: field.name(),
                kind,
                offset,
                len,
                local_offset,
            });
            offset += len;
            local_offset += kind.local_len();
        }
        Self {
            fields: out,
            field_set: fields.clone(),
            n_dofs: offset,
            n_cells: nc,
            n_q2_nodes,
            cell_q2_nodes,
            q2_coords,
            periodic,
            local_len: local_offset,
        }
    }

    /// Number of local dofs per cell (sum over fields).
    pub fn local_len(&self) -> usize {
        self.local_len
    }

    /// The dofs of the field called `name` (as [`Field::name`]).
    pub fn field(&self, name: &str) -> Option<&FieldDofs> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// The dofs of `f`, if the model has it.
    pub fn get(&self, f: Field) -> Option<&FieldDofs> {
        self.fields.iter().find(|d| d.field == f)
    }

    /// The first global dof of `f`; panics when the model has no such field.
    pub fn offset(&self, f: Field) -> usize {
        self.get(f)
            .unwrap_or_else(|| panic!("the model has no field {}", f.name()))
            .offset
    }

    /// The local layout of a cell's unknowns.
    pub fn layout(&self) -> LocalLayout {
        self.field_set.layout()
    }

    /// Copies every field that both dof maps have from `x_from` (laid out by `self`) into
    /// `x_to` (laid out by `to`), by field rather than by position, so that a state handed
    /// from one problem to another (a steady start of an unsteady run) cannot be shifted by
    /// a different field order. Both maps must be of the same mesh.
    pub fn copy_fields_into(&self, x_from: &[f64], to: &DofMap, x_to: &mut [f64]) {
        assert!(
            self.n_q2_nodes == to.n_q2_nodes && self.n_cells == to.n_cells,
            "dof maps of different meshes"
        );
        for f in &self.fields {
            if let Some(g) = to.get(f.field) {
                x_to[g.range()].copy_from_slice(&x_from[f.range()]);
            }
        }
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
        let mut nodes = crate::fem::periodic::natural_boundary_nodes(mesh, part);
        if self.periodic.is_some() {
            for n in &mut nodes {
                *n = self.q2_node(*n);
            }
            nodes.sort_unstable();
            nodes.dedup();
        }
        nodes
    }

    /// The global Q2 node of natural node `k` (vertex v: k = v; edge e: k = n_vertices + e;
    /// cell c: k = n_vertices + n_edges + c).
    pub fn q2_node(&self, k: usize) -> usize {
        match &self.periodic {
            Some(p) => p.node_of[k],
            None => k,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::dofmap::FieldSet;

    #[test]
    fn stokes_dof_counts_match_the_issue_figures() {
        // Q2/P1disc Stokes on the unit square: level 6 → 45,570, level 7 → 181,250.
        for (level, expect) in [(6, 45_570), (7, 181_250)] {
            let m = QuadMesh::unit_square(level);
            let d = DofMap::new(&m, &FieldSet::flow());
            assert_eq!(d.n_dofs, expect);
            assert_eq!(d.local_len(), 21);
        }
    }

    #[test]
    fn q2_node_coordinates_are_the_refined_mesh_vertices() {
        let m = QuadMesh::unit_square(2);
        let d = DofMap::new(&m, &FieldSet::level_set());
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
