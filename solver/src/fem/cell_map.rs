//! The cell map and what the element kernels need at each quadrature point.
//!
//! The map F: [−1, 1]² → K is the Q2 interpolant of the cell's 9 geometry nodes
//! (`QuadMesh::cell_geometry`): bilinear on straight cells, isoparametric on cells with a
//! curved boundary edge (SPEC §2). Physical gradients are ∇φ = J⁻ᵀ ∇̂φ̂.

use crate::fem::element::{p1_disc, q2, PressureBasis};
use crate::fem::mesh::QuadMesh;
use crate::fem::quadrature::QuadratureRule;

/// Reference-element tables of one quadrature rule, shared by all cells.
#[derive(Debug, Clone)]
pub struct ReferenceTables {
    pub rule: QuadratureRule,
    /// Q2 values at each point: `values[q][a]`.
    pub values: Vec<[f64; 9]>,
    /// Q2 reference gradients at each point: `gradients[q][a]`.
    pub gradients: Vec<[[f64; 2]; 9]>,
}

impl ReferenceTables {
    pub fn new(rule: QuadratureRule) -> Self {
        let values = rule.points.iter().map(|p| q2::values(*p)).collect();
        let gradients = rule.points.iter().map(|p| q2::gradients(*p)).collect();
        Self {
            rule,
            values,
            gradients,
        }
    }
    pub fn n_points(&self) -> usize {
        self.rule.len()
    }
}

/// Geometry at one quadrature point of one cell.
#[derive(Debug, Clone, Copy)]
pub struct PointGeometry {
    pub x: [f64; 2],
    /// Quadrature weight times |det J|.
    pub jxw: f64,
    /// Physical gradients of the 9 Q2 basis functions.
    pub grad: [[f64; 2]; 9],
    /// J(0) ξ: the point's reference coordinates ξ mapped by the Jacobian of the cell map
    /// at the reference centre, for the mapped P1disc basis
    /// ([`crate::fem::element::p1_disc::mapped_values`]). On a parallelogram it is x − x_c.
    pub tangent_offset: [f64; 2],
}

impl PointGeometry {
    /// The three P1disc pressure basis values of `basis` at this quadrature point of a cell
    /// with centre `xc` (here rather than on [`PressureBasis`]: the element does not depend
    /// on the cell map, the cell map on the element's Q2 functions).
    #[inline]
    pub fn pressure_values(&self, basis: PressureBasis, xc: [f64; 2]) -> [f64; 3] {
        match basis {
            PressureBasis::NonParametric => p1_disc::values(self.x, xc),
            PressureBasis::Mapped => p1_disc::mapped_values(self.tangent_offset),
        }
    }
}

/// The Jacobian ∂x_i/∂ŝ_j of the cell map with geometry `nodes` at the reference point
/// whose Q2 reference gradients are `ref_grad`.
#[inline]
pub fn map_jacobian(nodes: &[[f64; 2]; 9], ref_grad: &[[f64; 2]; 9]) -> [[f64; 2]; 2] {
    let mut jac = [[0.0; 2]; 2];
    for a in 0..9 {
        for i in 0..2 {
            jac[i][0] += nodes[a][i] * ref_grad[a][0];
            jac[i][1] += nodes[a][i] * ref_grad[a][1];
        }
    }
    jac
}

/// Maps one reference point: physical point, |det J| and physical Q2 gradients.
#[inline]
pub fn map_point(
    nodes: &[[f64; 2]; 9],
    values: &[f64; 9],
    ref_grad: &[[f64; 2]; 9],
) -> ([f64; 2], f64, [[f64; 2]; 9]) {
    let mut x = [0.0; 2];
    for a in 0..9 {
        for i in 0..2 {
            x[i] += nodes[a][i] * values[a];
        }
    }
    // jac[i][j] = ∂x_i/∂ŝ_j
    let jac = map_jacobian(nodes, ref_grad);
    let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
    let inv_det = 1.0 / det;
    // J⁻ᵀ = (1/det) [[j11, −j10], [−j01, j00]]
    let jit = [
        [jac[1][1] * inv_det, -jac[1][0] * inv_det],
        [-jac[0][1] * inv_det, jac[0][0] * inv_det],
    ];
    let mut grad = [[0.0; 2]; 9];
    for a in 0..9 {
        let g = ref_grad[a];
        grad[a] = [
            jit[0][0] * g[0] + jit[0][1] * g[1],
            jit[1][0] * g[0] + jit[1][1] * g[1],
        ];
    }
    (x, det, grad)
}

/// Geometry of every cell at every point of one rule, computed once per mesh and reused by
/// every assembly (Newton iterations, time steps).
#[derive(Debug, Clone)]
pub struct CellGeometry {
    pub tables: ReferenceTables,
    points: Vec<PointGeometry>,
    /// Centre x_c of each cell (image of the reference centre), for the P1disc basis.
    pub centres: Vec<[f64; 2]>,
    /// Smallest det J seen; negative means a tangled mesh.
    pub min_det: f64,
}

impl CellGeometry {
    pub fn new(mesh: &QuadMesh, rule: QuadratureRule) -> Self {
        let tables = ReferenceTables::new(rule);
        let nq = tables.n_points();
        let mut points = Vec::with_capacity(mesh.n_cells() * nq);
        let mut centres = Vec::with_capacity(mesh.n_cells());
        let mut min_det = f64::INFINITY;
        let centre_gradients = q2::gradients([0.0, 0.0]);
        for c in 0..mesh.n_cells() {
            let nodes = mesh.cell_geometry(c);
            centres.push(nodes[8]);
            let jc = map_jacobian(&nodes, &centre_gradients);
            for q in 0..nq {
                let (x, det, grad) = map_point(&nodes, &tables.values[q], &tables.gradients[q]);
                min_det = min_det.min(det);
                let xi = tables.rule.points[q];
                points.push(PointGeometry {
                    x,
                    jxw: tables.rule.weights[q] * det,
                    grad,
                    tangent_offset: [
                        jc[0][0] * xi[0] + jc[0][1] * xi[1],
                        jc[1][0] * xi[0] + jc[1][1] * xi[1],
                    ],
                });
            }
        }
        Self {
            tables,
            points,
            centres,
            min_det,
        }
    }

    pub fn n_points(&self) -> usize {
        self.tables.n_points()
    }

    /// The quadrature points of cell `c`.
    #[inline]
    pub fn cell(&self, c: usize) -> &[PointGeometry] {
        let nq = self.n_points();
        &self.points[c * nq..(c + 1) * nq]
    }
}
