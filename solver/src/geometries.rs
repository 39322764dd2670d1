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

/// Why a coarse mesh of a standard geometry could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GeometryError {
    #[error("{what} must be {expected}, got {got}")]
    Parameter {
        what: &'static str,
        expected: &'static str,
        got: String,
    },
    #[error(transparent)]
    Mesh(#[from] MeshError),
}

fn check(
    ok: bool,
    what: &'static str,
    expected: &'static str,
    got: impl std::fmt::Debug,
) -> Result<(), GeometryError> {
    if ok {
        Ok(())
    } else {
        Err(GeometryError::Parameter {
            what,
            expected,
            got: format!("{got:?}"),
        })
    }
}

/// The rectangle [x0, x1] × [y0, y1] as nx × ny equal cells, boundary parts "bottom",
/// "right", "top", "left" (all straight).
pub fn rectangle(
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    nx: usize,
    ny: usize,
) -> Result<QuadMesh, GeometryError> {
    check(
        x0.is_finite() && x1.is_finite() && x1 > x0,
        "the x-interval",
        "finite with x0 < x1",
        [x0, x1],
    )?;
    check(
        y0.is_finite() && y1.is_finite() && y1 > y0,
        "the y-interval",
        "finite with y0 < y1",
        [y0, y1],
    )?;
    check(
        nx >= 1 && ny >= 1,
        "the cell counts",
        "at least 1 × 1",
        [nx, ny],
    )?;
    Ok(QuadMesh::rectangle([x0, x1], [y0, y1], nx, ny))
}

/// The annulus r_inner < |x| < r_outer centred at the origin: `n_theta` sectors × `n_r`
/// rings of cells on the polar grid (equal angles, equal radial spacing). Boundary parts
/// "inner" and "outer" are exact circles ([`Curve::Circle`]), so refined boundary nodes and
/// the Q2 edge midpoints there lie on the circles (SPEC §2) and the discrete area converges
/// to π(R² − r²). Interior ring vertices are on circles too; refinement places the interior
/// nodes by straight midpoints, which keeps the cells valid without projecting them.
pub fn annulus(
    r_inner: f64,
    r_outer: f64,
    n_theta: usize,
    n_r: usize,
) -> Result<QuadMesh, GeometryError> {
    check(
        r_inner.is_finite() && r_outer.is_finite() && r_inner > 0.0 && r_outer > r_inner,
        "the radii",
        "finite with 0 < r_inner < r_outer",
        [r_inner, r_outer],
    )?;
    // three sectors would already be valid quads, but their straight coarse edges cut the
    // inner disk: four is the fewest for which every coarse cell stays convex and in the ring
    check(n_theta >= 4, "the number of sectors", "at least 4", n_theta)?;
    check(n_r >= 1, "the number of rings", "at least 1", n_r)?;
    let mut vertices = Vec::with_capacity(n_theta * (n_r + 1));
    for j in 0..=n_r {
        let r = r_inner + (r_outer - r_inner) * j as f64 / n_r as f64;
        for i in 0..n_theta {
            let a = std::f64::consts::TAU * i as f64 / n_theta as f64;
            vertices.push([r * a.cos(), r * a.sin()]);
        }
    }
    let id = |i: usize, j: usize| j * n_theta + (i % n_theta);
    let mut cells = Vec::with_capacity(n_theta * n_r);
    for j in 0..n_r {
        for i in 0..n_theta {
            // radially out, then along the outer arc, then back in: counter-clockwise
            cells.push([id(i, j), id(i, j + 1), id(i + 1, j + 1), id(i + 1, j)]);
        }
    }
    let mut bnd = Vec::new();
    for i in 0..n_theta {
        bnd.push(([id(i, 0), id(i + 1, 0)], 0));
        bnd.push(([id(i, n_r), id(i + 1, n_r)], 1));
    }
    let parts = vec![
        BoundaryPart {
            name: "inner".into(),
            curve: Curve::Circle {
                centre: [0.0, 0.0],
                radius: r_inner,
            },
        },
        BoundaryPart {
            name: "outer".into(),
            curve: Curve::Circle {
                centre: [0.0, 0.0],
                radius: r_outer,
            },
        },
    ];
    Ok(QuadMesh::new(vertices, cells, parts, &bnd)?)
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

    fn polygon_area(m: &QuadMesh) -> f64 {
        m.cells
            .iter()
            .map(|c| signed_area(&c.map(|v| m.vertices[v])))
            .sum()
    }

    #[test]
    fn annulus_area_converges_at_second_order_and_boundary_nodes_lie_on_the_circles() {
        let (r, big_r) = (0.3, 0.5);
        let exact = std::f64::consts::PI * (big_r * big_r - r * r);
        let coarse = annulus(r, big_r, 8, 2).unwrap();
        assert_eq!(coarse.n_cells(), 16);
        let errs: Vec<f64> = (0..6)
            .map(|l| (polygon_area(&coarse.refined(l)) - exact).abs())
            .collect();
        // inscribed polygons: the error is O(h²), ratio 4 per refinement
        for l in 2..6 {
            let rate = (errs[l - 1] / errs[l]).log2();
            assert!(
                (rate - 2.0).abs() < 0.05,
                "level {l}: rate {rate} ({errs:?})"
            );
        }
        let fine = coarse.refined(3);
        let mut on = [0usize; 2];
        for (e, part) in fine.edge_boundary.iter().enumerate() {
            let Some(part) = part else { continue };
            let radius = [r, big_r][*part];
            for p in fine.edges[e]
                .map(|v| fine.vertices[v])
                .into_iter()
                .chain([fine.edge_midpoint(e)])
            {
                let d = (p[0] * p[0] + p[1] * p[1]).sqrt();
                assert!((d - radius).abs() < 1e-14, "part {part}: |x| = {d}");
            }
            on[*part] += 1;
        }
        // 8 sectors × 2³ edges on each circle
        assert_eq!(on, [64, 64]);
    }

    #[test]
    fn bad_geometry_parameters_are_errors() {
        assert!(matches!(
            annulus(0.5, 0.3, 8, 2),
            Err(GeometryError::Parameter { .. })
        ));
        assert!(matches!(
            annulus(0.3, 0.5, 3, 2),
            Err(GeometryError::Parameter { .. })
        ));
        assert!(matches!(
            rectangle(0.0, 1.0, 1.0, 1.0, 2, 2),
            Err(GeometryError::Parameter { .. })
        ));
        let r = rectangle(0.0, 2.0, -1.0, 1.0, 4, 2).unwrap();
        assert_eq!(r.n_cells(), 8);
        for name in ["left", "right", "bottom", "top"] {
            assert!(r.boundary_part(name).is_some(), "{name}");
        }
        assert!((polygon_area(&r) - 4.0).abs() < 1e-14);
    }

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
