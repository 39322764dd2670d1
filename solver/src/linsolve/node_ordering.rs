//! Fill-reducing column orderings from the mesh instead of the dof graph.
//!
//! In a Q2/P1disc system every Q2 node carries one dof per Q2 field (u₁, u₂, and B₁₁, B₁₂,
//! B₂₂ for the elastic model) and every cell one P1disc block, and all dofs of a node couple
//! alike. METIS on the dof graph of AᵀA (`linsolve::metis`, formerly the default) spends
//! most of its time forming that graph and compressing those identical vertices again.
//! Here the ordering comes from the mesh, the dofs of a node are kept consecutive, and the
//! result depends only on the mesh and the field layout ([`DofNodes`]), so it is computed
//! once per layout and reused for every factorisation of a run.
//!
//! Why separators of G(AᵀA): faer factors with partial (row) pivoting, whose L and U fit in
//! the Cholesky factor of (AQ)ᵀ(AQ) (George & Ng 1987), and the symbolic analysis allocates
//! exactly that bound. The two parts a separator leaves must therefore be independent in
//! G(AᵀA), where columns are adjacent when they share a row: with nodes adjacent when they
//! share a cell, no node may couple to both parts.
//!
//! [`NodeGraph::Cells`] (the default) dissects the *cell* graph (cells adjacent when they
//! share a node) recursively with METIS vertex separators (`METIS_ComputeVertexSeparator`,
//! Karypis & Kumar 1998), down to parts of [`LEAF_CELLS`] cells, and places every node in the
//! highest part or separator of the dissection tree among its cells'. If the cell sets L and
//! R share no node, a node whose cells all lie in L and one whose cells all lie in R have no
//! common neighbour node (that neighbour would lie in a cell of L and in one of R sharing
//! it), so the node separator is a separator of G(AᵀA). A band of one cell (two lines of
//! vertices and edge midpoints with the cells' P1disc blocks between) is also the thinnest
//! such separator in a quadrilateral mesh, so nothing is lost by working with whole cells.
//! Measured on the condensed Stokes Jacobian of MMS level 6 (37,378 unknowns, one thread,
//! CPU time, `cargo run --release --example node_ordering -- 6`): 0.05 s and a fill bound
//! nnz(L+U) of 29.4M, against 0.6 s and 29.9M for METIS on the dof graph of AᵀA; level 7
//! 0.2 s / 154.7M against 3.4 s / 155.8M, and less fill on the DFG channel and for the
//! elastic layout too. Dissecting all the way down matters: parts of 64 cells ordered by
//! AMD on their nodes give 31.7M at level 6.
//!
//! [`NodeGraph::QuotientAtA`] orders the node quotient of G(AᵀA) (nodes adjacent when some
//! node shares a cell with both) by `METIS_NodeND` with the nodes' dof counts as weights:
//! the direct reading of "order the node graph", kept for comparison; its graph has about a
//! million edges at level 6, so METIS alone takes 0.25 s, and the fill is 30.3M.

use std::sync::{Arc, OnceLock};

use super::metis::{metis_nested_dissection, metis_vertex_separator};
use super::LinearSolverError;
use crate::fem::dofmap::{DofMap, FieldKind};
use crate::sparse::SparsityPattern;

/// Parts of the cell dissection with at most this many cells are not split further (their
/// nodes are few: with two cells, the two P1disc blocks and the shared edge's midpoint).
/// One and two give the same fill at level 6; three gives 1 % more.
pub const LEAF_CELLS: usize = 2;

const NAME: &str = "node ordering";

/// The mesh structure of a matrix' unknowns: which node each dof belongs to and which
/// nodes each cell has. Built from a dof map ([`DofNodes::of_dofmap`]).
#[derive(Clone)]
pub struct DofNodes {
    node_of: Vec<usize>,
    n_nodes: usize,
    cell_ptr: Vec<usize>,
    cell_nodes: Vec<usize>,
    /// The cell-dissection order, computed on first use.
    cell_order: Arc<OnceLock<Vec<usize>>>,
}

impl std::fmt::Debug for DofNodes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "DofNodes {{ {} dofs, {} nodes, {} cells }}",
            self.node_of.len(),
            self.n_nodes,
            self.n_cells()
        )
    }
}

impl PartialEq for DofNodes {
    fn eq(&self, other: &Self) -> bool {
        self.node_of == other.node_of
            && self.n_nodes == other.n_nodes
            && self.cell_ptr == other.cell_ptr
            && self.cell_nodes == other.cell_nodes
    }
}

impl Eq for DofNodes {}

impl DofNodes {
    /// `node_of[dof]` in `0..n_nodes`; the nodes of cell c are
    /// `cell_nodes[cell_ptr[c]..cell_ptr[c + 1]]`.
    pub fn new(
        node_of: Vec<usize>,
        n_nodes: usize,
        cell_ptr: Vec<usize>,
        cell_nodes: Vec<usize>,
    ) -> Result<Self, LinearSolverError> {
        let bad = |detail: String| LinearSolverError::Backend {
            solver: NAME,
            detail,
        };
        if let Some(&v) = node_of.iter().chain(&cell_nodes).find(|&&v| v >= n_nodes) {
            return Err(bad(format!("node {v} out of range (0..{n_nodes})")));
        }
        if cell_ptr.first() != Some(&0)
            || cell_ptr.last() != Some(&cell_nodes.len())
            || cell_ptr.windows(2).any(|w| w[0] > w[1])
        {
            return Err(bad(
                "cell pointers are not increasing offsets into the cell nodes".into(),
            ));
        }
        Ok(Self {
            node_of,
            n_nodes,
            cell_ptr,
            cell_nodes,
            cell_order: Arc::new(OnceLock::new()),
        })
    }

    /// The node of every dof of `dofs`: Q2 node k is node k for every Q2 field, the P1disc
    /// block of cell c (all P1disc fields) is node `n_q2_nodes + c`.
    pub fn of_dofmap(dofs: &DofMap) -> Self {
        let mut node_of = vec![0; dofs.n_dofs];
        for f in &dofs.fields {
            for k in 0..f.len {
                node_of[f.offset + k] = match f.kind {
                    FieldKind::Q2 => k,
                    FieldKind::P1Disc => dofs.n_q2_nodes + k / 3,
                };
            }
        }
        let mut cell_ptr = vec![0];
        let mut cell_nodes = Vec::new();
        for (c, q2) in dofs.cell_q2_nodes.iter().enumerate() {
            cell_nodes.extend_from_slice(q2);
            cell_nodes.push(dofs.n_q2_nodes + c);
            cell_ptr.push(cell_nodes.len());
        }
        Self::new(
            node_of,
            dofs.n_q2_nodes + dofs.n_cells,
            cell_ptr,
            cell_nodes,
        )
        .expect("a dof map's nodes are in range")
    }

    pub fn n_dofs(&self) -> usize {
        self.node_of.len()
    }

    pub fn n_cells(&self) -> usize {
        self.cell_ptr.len() - 1
    }

    /// The same mesh for the dofs `kept` of this system (`kept[k]` = the old dof of new dof
    /// `k`), e.g. those static condensation keeps (`CellBlocks::kept_dofs`).
    pub fn restrict(&self, kept: &[usize]) -> Self {
        Self {
            node_of: kept.iter().map(|&d| self.node_of[d]).collect(),
            n_nodes: self.n_nodes,
            cell_ptr: self.cell_ptr.clone(),
            cell_nodes: self.cell_nodes.clone(),
            cell_order: Arc::new(OnceLock::new()),
        }
    }

    /// The column order of the cell dissection ([`NodeGraph::Cells`]), computed once.
    pub fn cell_dissection(&self) -> Result<&[usize], LinearSolverError> {
        if let Some(p) = self.cell_order.get() {
            return Ok(p);
        }
        let p = cell_dissection(self)?;
        Ok(self.cell_order.get_or_init(|| p))
    }

    /// Dofs of every node, in increasing dof order (that is field order): CSR.
    fn node_dofs(&self) -> (Vec<usize>, Vec<usize>) {
        let mut ptr = vec![0usize; self.n_nodes + 1];
        for &v in &self.node_of {
            ptr[v + 1] += 1;
        }
        for v in 0..self.n_nodes {
            ptr[v + 1] += ptr[v];
        }
        let mut next = ptr.clone();
        let mut dofs = vec![0usize; self.node_of.len()];
        for (d, &v) in self.node_of.iter().enumerate() {
            dofs[next[v]] = d;
            next[v] += 1;
        }
        (ptr, dofs)
    }
}

/// Which graph is dissected (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeGraph {
    /// Recursive METIS separators of the cell graph; depends on the mesh only.
    Cells,
    /// `METIS_NodeND` on the node quotient of G(AᵀA) of the matrix pattern.
    QuotientAtA,
}

/// The column order (`perm[k]` = the dof eliminated k-th, the dofs of a node consecutive)
/// for a matrix with pattern `p` whose dofs are described by `nodes`.
pub fn node_ordering(
    p: &SparsityPattern,
    nodes: &DofNodes,
    graph: NodeGraph,
) -> Result<Vec<usize>, LinearSolverError> {
    if nodes.n_dofs() != p.n() {
        return Err(LinearSolverError::Backend {
            solver: NAME,
            detail: format!(
                "the dof-to-node map has {} dofs for a {n}×{n} matrix",
                nodes.n_dofs(),
                n = p.n()
            ),
        });
    }
    match graph {
        NodeGraph::Cells => Ok(nodes.cell_dissection()?.to_vec()),
        NodeGraph::QuotientAtA => quotient_ata_nested_dissection(p, nodes),
    }
}

/// Node → cells (CSR) and the cell graph (cells adjacent when they share a node).
struct CellGraph {
    xadj: Vec<usize>,
    adjncy: Vec<usize>,
    node_cell_ptr: Vec<usize>,
    node_cells: Vec<usize>,
}

impl CellGraph {
    fn new(m: &DofNodes) -> Self {
        let (nc, nn) = (m.n_cells(), m.n_nodes);
        let mut ptr = vec![0usize; nn + 1];
        for &v in &m.cell_nodes {
            ptr[v + 1] += 1;
        }
        for v in 0..nn {
            ptr[v + 1] += ptr[v];
        }
        let mut next = ptr.clone();
        let mut node_cells = vec![0usize; m.cell_nodes.len()];
        for c in 0..nc {
            for &v in &m.cell_nodes[m.cell_ptr[c]..m.cell_ptr[c + 1]] {
                node_cells[next[v]] = c;
                next[v] += 1;
            }
        }
        let mut mark = vec![usize::MAX; nc];
        let mut xadj = Vec::with_capacity(nc + 1);
        let mut adjncy = Vec::new();
        xadj.push(0);
        for c in 0..nc {
            mark[c] = c;
            for &v in &m.cell_nodes[m.cell_ptr[c]..m.cell_ptr[c + 1]] {
                for &d in &node_cells[ptr[v]..ptr[v + 1]] {
                    if mark[d] != c {
                        mark[d] = c;
                        adjncy.push(d);
                    }
                }
            }
            xadj.push(adjncy.len());
        }
        Self {
            xadj,
            adjncy,
            node_cell_ptr: ptr,
            node_cells,
        }
    }
}

/// The dissection tree in postorder: `tree_of[cell]` is the number of the part or separator
/// holding the cell, children numbered before their parent.
struct Dissection<'a> {
    g: &'a CellGraph,
    tree_of: Vec<usize>,
    n_tree: usize,
    /// scratch: position of a cell in the current part
    local: Vec<usize>,
}

impl Dissection<'_> {
    fn assign(&mut self, cells: &[usize]) {
        for &c in cells {
            self.tree_of[c] = self.n_tree;
        }
        self.n_tree += 1;
    }

    fn dissect(&mut self, cells: Vec<usize>) -> Result<(), LinearSolverError> {
        if cells.len() <= LEAF_CELLS {
            self.assign(&cells);
            return Ok(());
        }
        for (k, &c) in cells.iter().enumerate() {
            self.local[c] = k;
        }
        let mut xadj = Vec::with_capacity(cells.len() + 1);
        let mut adjncy = Vec::new();
        xadj.push(0);
        for &c in &cells {
            for &d in &self.g.adjncy[self.g.xadj[c]..self.g.xadj[c + 1]] {
                let k = self.local[d];
                if k < cells.len() && cells[k] == d {
                    adjncy.push(k);
                }
            }
            xadj.push(adjncy.len());
        }
        let part = metis_vertex_separator(&xadj, &adjncy, None)?;
        let mut sides: [Vec<usize>; 3] = Default::default();
        for (k, &c) in cells.iter().enumerate() {
            sides[part[k].min(2)].push(c);
        }
        let [left, right, separator] = sides;
        if left.is_empty() || right.is_empty() {
            // no split found (a clique): one part
            self.assign(&cells);
            return Ok(());
        }
        self.dissect(left)?;
        self.dissect(right)?;
        self.assign(&separator);
        Ok(())
    }
}

fn cell_dissection(m: &DofNodes) -> Result<Vec<usize>, LinearSolverError> {
    let (nc, nn) = (m.n_cells(), m.n_nodes);
    let g = CellGraph::new(m);
    let mut d = Dissection {
        g: &g,
        tree_of: vec![0; nc],
        n_tree: 0,
        local: vec![usize::MAX; nc],
    };
    d.dissect((0..nc).collect())?;
    // a node goes to the highest tree node among its cells' (they lie on one path to the
    // root: the cells of a node are pairwise adjacent, so no separator splits them); nodes in
    // no cell go last
    let key = |v: usize| {
        g.node_cells[g.node_cell_ptr[v]..g.node_cell_ptr[v + 1]]
            .iter()
            .map(|&c| d.tree_of[c])
            .max()
            .unwrap_or(d.n_tree)
    };
    let (dptr, dofs) = m.node_dofs();
    // counting sort of the nodes by tree node, then each node's dofs
    let mut bucket = vec![0usize; d.n_tree + 2];
    let keys: Vec<usize> = (0..nn).map(key).collect();
    for v in 0..nn {
        bucket[keys[v] + 1] += dptr[v + 1] - dptr[v];
    }
    for t in 0..=d.n_tree {
        bucket[t + 1] += bucket[t];
    }
    let mut perm = vec![0usize; m.n_dofs()];
    for v in 0..nn {
        let t = keys[v];
        let nd = dptr[v + 1] - dptr[v];
        perm[bucket[t]..bucket[t] + nd].copy_from_slice(&dofs[dptr[v]..dptr[v + 1]]);
        bucket[t] += nd;
    }
    Ok(perm)
}

fn quotient_ata_nested_dissection(
    p: &SparsityPattern,
    m: &DofNodes,
) -> Result<Vec<usize>, LinearSolverError> {
    let (dptr, dofs) = m.node_dofs();
    // compact numbering of the nodes that carry dofs
    let used: Vec<usize> = (0..m.n_nodes).filter(|&v| dptr[v + 1] > dptr[v]).collect();
    let mut compact = vec![usize::MAX; m.n_nodes];
    for (k, &v) in used.iter().enumerate() {
        compact[v] = k;
    }
    let nv = used.len();
    // node quotient of G(A + Aᵀ)
    let (cp, ri) = (p.col_ptr(), p.row_idx());
    let mut mark = vec![usize::MAX; nv];
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for (k, &v) in used.iter().enumerate() {
        mark[k] = k;
        for &d in &dofs[dptr[v]..dptr[v + 1]] {
            for &i in &ri[cp[d]..cp[d + 1]] {
                let w = compact[m.node_of[i]];
                if mark[w] != k {
                    mark[w] = k;
                    adj[k].push(w);
                }
            }
        }
    }
    let mut sym = adj.clone();
    for (k, l) in adj.iter().enumerate() {
        for &w in l {
            sym[w].push(k);
        }
    }
    // its square: the node quotient of G(AᵀA)
    mark.iter_mut().for_each(|x| *x = usize::MAX);
    let mut xadj = Vec::with_capacity(nv + 1);
    let mut adjncy = Vec::new();
    xadj.push(0);
    for k in 0..nv {
        mark[k] = k;
        for &i in &sym[k] {
            for &w in std::iter::once(&i).chain(&sym[i]) {
                if mark[w] != k {
                    mark[w] = k;
                    adjncy.push(w);
                }
            }
        }
        xadj.push(adjncy.len());
    }
    let weight: Vec<usize> = used.iter().map(|&v| dptr[v + 1] - dptr[v]).collect();
    let order = metis_nested_dissection(&xadj, &adjncy, Some(&weight))?;
    let mut perm = Vec::with_capacity(p.n());
    for k in order {
        let v = used[k];
        perm.extend_from_slice(&dofs[dptr[v]..dptr[v + 1]]);
    }
    Ok(perm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::mesh::QuadMesh;
    use crate::flow::boundary::dirichlet_everywhere;
    use crate::flow::navier_stokes::ViscousForm;
    use crate::flow::steady::SteadyFlow;
    use crate::linsolve::condensation::StaticCondensation;
    use crate::linsolve::faer_lu::{tests::rel_diff, FaerLu, Ordering};
    use crate::linsolve::LinearSolver;
    use crate::newton::NewtonSettings;
    use crate::sparse::CscMatrix;

    /// The Navier–Stokes Jacobian (ν = 0.05, a non-trivial state) on the distorted unit
    /// square at `level`, its condensed matrix and the node maps of both.
    fn jacobian(level: usize) -> (CscMatrix, CscMatrix, DofNodes, DofNodes) {
        let mesh = QuadMesh::distorted_unit_square(level);
        let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]), 0.3 * p[0]];
        let f = |p: [f64; 2]| [p[0].cos(), p[0] * p[1]];
        let problem = SteadyFlow {
            nu: 0.05,
            convection: true,
            viscous: ViscousForm::Gradient,
            forcing: Some(&f),
            boundary: dirichlet_everywhere(&mesh, &g),
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings::default(),
        };
        let (disc, mut x) = problem.discretise(&mesh).unwrap();
        for (i, v) in x.iter_mut().enumerate() {
            *v += 0.1 * ((i * 13 % 7) as f64 - 3.0);
        }
        let asm = &disc.assembler;
        let mut jac = asm.new_matrix();
        let mut r = vec![0.0; asm.n_dofs()];
        asm.residual_and_jacobian(&problem.kernel(), &x, &mut r, &mut jac);
        let blocks = Arc::new(crate::discretisation::cell_blocks(&asm.dofs));
        let mut sc = StaticCondensation::new(Box::new(FaerLu::new()), blocks.clone());
        sc.factor(&jac).unwrap();
        let reduced = sc.reduced_matrix().unwrap().clone();
        let nodes = DofNodes::of_dofmap(&asm.dofs);
        let kept = nodes.restrict(&blocks.kept_dofs(asm.n_dofs()));
        (jac, reduced, nodes, kept)
    }

    fn check_permutation(perm: &[usize], nodes: &DofNodes) {
        let n = nodes.n_dofs();
        assert_eq!(perm.len(), n);
        let mut seen = vec![false; n];
        for &d in perm {
            assert!(d < n && !seen[d], "not a permutation");
            seen[d] = true;
        }
        // the dofs of a node are consecutive: each node is entered once
        let mut entered = vec![false; nodes.n_nodes];
        for (k, &d) in perm.iter().enumerate() {
            let v = nodes.node_of[d];
            if k == 0 || nodes.node_of[perm[k - 1]] != v {
                assert!(!entered[v], "the dofs of node {v} are split");
                entered[v] = true;
            }
        }
    }

    #[test]
    fn node_orderings_are_permutations_with_the_dofs_of_a_node_together() {
        let (full, reduced, nodes, kept) = jacobian(3);
        for graph in [NodeGraph::Cells, NodeGraph::QuotientAtA] {
            check_permutation(
                &node_ordering(&full.pattern, &nodes, graph).unwrap(),
                &nodes,
            );
            check_permutation(
                &node_ordering(&reduced.pattern, &kept, graph).unwrap(),
                &kept,
            );
        }
        // a map for another system is refused, not used
        assert!(node_ordering(&reduced.pattern, &nodes, NodeGraph::Cells).is_err());
    }

    #[test]
    fn the_cell_dissection_is_computed_once_per_layout() {
        let (_, reduced, _, kept) = jacobian(2);
        let first = kept.cell_dissection().unwrap().as_ptr();
        let _ = node_ordering(&reduced.pattern, &kept, NodeGraph::Cells).unwrap();
        assert_eq!(kept.cell_dissection().unwrap().as_ptr(), first);
    }

    #[test]
    fn node_ordered_factorisations_solve_like_the_dof_ordering() {
        let (full, reduced, nodes, kept) = jacobian(3);
        for (a, m) in [(&full, nodes), (&reduced, kept)] {
            let b: Vec<f64> = (0..a.n()).map(|i| 1.0 + (i as f64 * 0.7).sin()).collect();
            let mut reference = FaerLu::with_ordering(Ordering::Metis);
            reference.factor(a).unwrap();
            let mut x_ref = b.clone();
            reference.solve_in_place(&mut x_ref).unwrap();
            let m = Arc::new(m);
            for graph in [NodeGraph::Cells, NodeGraph::QuotientAtA] {
                let mut s = FaerLu::with_ordering(Ordering::Nodes {
                    nodes: m.clone(),
                    graph,
                });
                s.factor(a).unwrap();
                let mut x = b.clone();
                s.solve_in_place(&mut x).unwrap();
                let bn = b.iter().map(|v| v * v).sum::<f64>().sqrt();
                let res = a.residual_norm(&x, &b) / bn;
                assert!(res < 1e-13, "{graph:?}: relative residual {res:e}");
                // both are backward stable; the solutions differ by κ·ε at most
                let d = rel_diff(&x, &x_ref);
                let bound = 1e-15 * s.condition_estimate().max(reference.condition_estimate());
                assert!(
                    d < bound.max(1e-13),
                    "{graph:?}: |x − x_ref|/|x_ref| = {d:e}, κ·ε ≈ {bound:e}"
                );
            }
        }
    }
}
