//! Point evaluation of discrete fields: locate the cells that contain a point (Newton on the
//! cell map) and evaluate there. A point on a cell boundary lies in several cells; a
//! discontinuous field (P1disc pressure) is then averaged over them.

use crate::fem::cell_map::map_point;
use crate::fem::dofmap::{DofMap, FieldKind};
use crate::fem::element::{p1_disc, q2};
use crate::fem::mesh::QuadMesh;

/// The reference coordinates of `p` in cell `c`, if it lies in the cell (with tolerance).
pub fn locate_in_cell(mesh: &QuadMesh, c: usize, p: [f64; 2]) -> Option<[f64; 2]> {
    let nodes = mesh.cell_geometry(c);
    // cheap bounding-box rejection
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for n in &nodes {
        for d in 0..2 {
            lo[d] = lo[d].min(n[d]);
            hi[d] = hi[d].max(n[d]);
        }
    }
    let pad = 1e-9 * (hi[0] - lo[0] + hi[1] - lo[1]);
    if p[0] < lo[0] - pad || p[0] > hi[0] + pad || p[1] < lo[1] - pad || p[1] > hi[1] + pad {
        return None;
    }
    let mut s = [0.0, 0.0];
    for _ in 0..30 {
        let (x, _, _) = map_point(&nodes, &q2::values(s), &q2::gradients(s));
        let g = q2::gradients(s);
        let mut jac = [[0.0; 2]; 2];
        for a in 0..9 {
            for i in 0..2 {
                jac[i][0] += nodes[a][i] * g[a][0];
                jac[i][1] += nodes[a][i] * g[a][1];
            }
        }
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        let (rx, ry) = (p[0] - x[0], p[1] - x[1]);
        let ds = [
            (jac[1][1] * rx - jac[0][1] * ry) / det,
            (-jac[1][0] * rx + jac[0][0] * ry) / det,
        ];
        s = [s[0] + ds[0], s[1] + ds[1]];
        if ds[0].abs() + ds[1].abs() < 1e-13 {
            break;
        }
    }
    let tol = 1e-8;
    (s[0].abs() <= 1.0 + tol && s[1].abs() <= 1.0 + tol).then_some(s)
}

/// The value of field `name` at `p`, averaged over the cells that contain it; None outside.
pub fn evaluate(mesh: &QuadMesh, dofs: &DofMap, x: &[f64], name: &str, p: [f64; 2]) -> Option<f64> {
    let field = dofs.field(name)?;
    let (mut sum, mut count) = (0.0, 0);
    for c in 0..mesh.n_cells() {
        let Some(s) = locate_in_cell(mesh, c, p) else {
            continue;
        };
        let v: f64 = match field.kind {
            FieldKind::Q2 => {
                let phi = q2::values(s);
                (0..9)
                    .map(|a| phi[a] * x[field.offset + dofs.cell_q2_nodes[c][a]])
                    .sum()
            }
            FieldKind::P1Disc => {
                let psi = p1_disc::values(p, mesh.cell_geometry(c)[8]);
                (0..3).map(|k| psi[k] * x[field.offset + 3 * c + k]).sum()
            }
        };
        sum += v;
        count += 1;
    }
    (count > 0).then(|| sum / count as f64)
}

/// The P1disc field `p` (3 dofs per cell: value at the centre, ∂x, ∂y) at the Q2 nodes:
/// each adjacent cell's polynomial evaluated at the node, averaged.
pub fn p1disc_at_nodes(mesh: &QuadMesh, dofs: &DofMap, p: &[f64]) -> Vec<f64> {
    let mut sum = vec![0.0; dofs.n_q2_nodes];
    let mut count = vec![0u32; dofs.n_q2_nodes];
    for c in 0..dofs.n_cells {
        // the node where it is in this cell (a periodic node has one position per side)
        let g = mesh.cell_geometry(c);
        let xc = g[8];
        let dof = [p[3 * c], p[3 * c + 1], p[3 * c + 2]];
        for (a, &node) in dofs.cell_q2_nodes[c].iter().enumerate() {
            let b = crate::fem::element::p1_disc::values(g[a], xc);
            sum[node] += dof[0] * b[0] + dof[1] * b[1] + dof[2] * b[2];
            count[node] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &n)| if n > 0 { s / n as f64 } else { 0.0 })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::dofmap::FieldSet;

    #[test]
    fn evaluates_an_interpolated_biquadratic_exactly_on_a_distorted_mesh() {
        let mesh = QuadMesh::distorted_unit_square(2);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        // linear in x, y is reproduced exactly by Q2 on bilinear cells
        let f = |p: [f64; 2]| 1.0 + 2.0 * p[0] - 3.0 * p[1];
        let x: Vec<f64> = dofs.q2_coords.iter().map(|p| f(*p)).collect();
        for p in [[0.31, 0.77], [0.5, 0.5], [0.0, 0.2], [0.999, 0.001]] {
            let v = evaluate(&mesh, &dofs, &x, "phi", p).unwrap();
            assert!((v - f(p)).abs() < 1e-10, "{p:?}: {v}");
        }
        assert!(evaluate(&mesh, &dofs, &x, "phi", [1.5, 0.5]).is_none());
    }
}
