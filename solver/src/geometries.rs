//! Coarse meshes of the standard geometries, ready for hierarchical refinement: the exact
//! boundary curves go with them, so refined boundary nodes land on the true boundary (SPEC §2).

use crate::mesh::{BoundaryPart, Curve, MeshError, QuadMesh};

/// The DFG "flow around a cylinder" channel (Schäfer & Turek 1996): [0, 2.2] × [0, 0.41]
/// with a circular hole of radius 0.05 centred at (0.2, 0.2). Boundary parts "inflow"
/// (x = 0), "outflow" (x = 2.2), "wall" (y = 0 and y = 0.41), "cylinder" (exact circle).
///
/// Layout: eight cells in a ring between the circle and the square [0.1, 0.3]², whose sides
/// are split at their midpoints; a tensor grid around it, graded downstream (x-lines up to
/// spacing 0.25, y-lines 0, 0.1, 0.2, 0.3, 0.41). 56 coarse cells.
pub fn dfg_channel() -> Result<QuadMesh, MeshError> {
    let (cx, cy, r) = (0.2, 0.2, 0.05);
    let xs = [
        0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.45, 1.7, 1.95, 2.2,
    ];
    let ys = [0.0, 0.1, 0.2, 0.3, 0.41];
    let (nx, ny) = (xs.len(), ys.len());
    let mut vertices = Vec::new();
    for y in ys {
        for x in xs {
            vertices.push([x, y]);
        }
    }
    let grid = |i: usize, j: usize| j * nx + i;
    // the box [0.1, 0.3]²: x-indices 1..=3, y-indices 1..=3; its centre (2, 2) is the
    // cylinder centre and is not used
    let mut cells = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            if (1..3).contains(&i) && (1..3).contains(&j) {
                continue;
            }
            cells.push([
                grid(i, j),
                grid(i + 1, j),
                grid(i + 1, j + 1),
                grid(i, j + 1),
            ]);
        }
    }
    // ring: box points at angles 0, 45, …, 315 degrees, and the circle points at the same angles
    let box_pts = [
        grid(3, 2),
        grid(3, 3),
        grid(2, 3),
        grid(1, 3),
        grid(1, 2),
        grid(1, 1),
        grid(2, 1),
        grid(3, 1),
    ];
    let first_circle = vertices.len();
    for k in 0..8 {
        let a = std::f64::consts::FRAC_PI_4 * k as f64;
        vertices.push([cx + r * a.cos(), cy + r * a.sin()]);
    }
    let circle = |k: usize| first_circle + (k % 8);
    for k in 0..8 {
        cells.push([circle(k), box_pts[k], box_pts[(k + 1) % 8], circle(k + 1)]);
    }
    let parts = vec![
        BoundaryPart {
            name: "inflow".into(),
            curve: Curve::Straight,
        },
        BoundaryPart {
            name: "outflow".into(),
            curve: Curve::Straight,
        },
        BoundaryPart {
            name: "wall".into(),
            curve: Curve::Straight,
        },
        BoundaryPart {
            name: "cylinder".into(),
            curve: Curve::Circle {
                centre: [cx, cy],
                radius: r,
            },
        },
    ];
    let mut bnd = Vec::new();
    for j in 0..ny - 1 {
        bnd.push(([grid(0, j), grid(0, j + 1)], 0));
        bnd.push(([grid(nx - 1, j), grid(nx - 1, j + 1)], 1));
    }
    for i in 0..nx - 1 {
        bnd.push(([grid(i, 0), grid(i + 1, 0)], 2));
        bnd.push(([grid(i, ny - 1), grid(i + 1, ny - 1)], 2));
    }
    for k in 0..8 {
        bnd.push(([circle(k), circle(k + 1)], 3));
    }
    // the unused box centre vertex stays in the list but belongs to no cell: drop it
    compact(vertices, cells, parts, &bnd)
}

/// Builds a mesh after removing vertices no cell uses (and renumbering).
fn compact(
    vertices: Vec<[f64; 2]>,
    cells: Vec<[usize; 4]>,
    parts: Vec<BoundaryPart>,
    bnd: &[([usize; 2], usize)],
) -> Result<QuadMesh, MeshError> {
    let mut new_index = vec![usize::MAX; vertices.len()];
    let mut kept = Vec::new();
    for c in &cells {
        for &v in c {
            if new_index[v] == usize::MAX {
                new_index[v] = kept.len();
                kept.push(vertices[v]);
            }
        }
    }
    let cells = cells.iter().map(|c| c.map(|v| new_index[v])).collect();
    let bnd: Vec<_> = bnd
        .iter()
        .map(|(e, p)| ([new_index[e[0]], new_index[e[1]]], *p))
        .collect();
    QuadMesh::new(kept, cells, parts, &bnd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::signed_area;

    #[test]
    fn dfg_channel_area_converges_to_the_exact_one() {
        // exact fluid area: 2.2·0.41 − π·0.05²; cells are straight-sided, so the polygon
        // area converges at second order in h as boundary nodes move onto the circle
        let exact = 2.2 * 0.41 - std::f64::consts::PI * 0.05f64.powi(2);
        let coarse = dfg_channel().unwrap();
        assert_eq!(coarse.n_cells(), 56);
        let mut last = f64::INFINITY;
        for level in 0..5 {
            let m = coarse.refined(level);
            let area: f64 = m
                .cells
                .iter()
                .map(|c| signed_area(&c.map(|v| m.vertices[v])))
                .sum();
            let err = (area - exact).abs();
            assert!(err < last / 3.0 || level == 0, "level {level}: {err}");
            last = err;
        }
        assert!(last < 1e-5);
    }
}
