//! Coarse meshes of the standard geometries, ready for hierarchical refinement: the exact
//! boundary curves go with them, so refined boundary nodes land on the true boundary (SPEC §2).

use crate::fem::mesh::{BoundaryPart, Curve, MeshError, QuadMesh};

/// The DFG "flow around a cylinder" channel (Schäfer & Turek 1996): [0, 2.2] × [0, 0.41]
/// with a circular hole of radius 0.05 centred at (0.2, 0.2). Boundary parts "inflow"
/// (x = 0), "outflow" (x = 2.2), "wall" (y = 0 and y = 0.41), "cylinder" (exact circle).
///
/// The coarse mesh is [`DfgChannelMesh::default`]: 16 cells around the cylinder in two
/// radial layers, 160 coarse cells.
pub fn dfg_channel() -> Result<QuadMesh, MeshError> {
    DfgChannelMesh::default().build()
}

/// A family of coarse meshes of the DFG channel: an O-grid of `4 · per_side` cells around
/// the cylinder in `layers` radial layers, inside the box [0.1, 0.3]², and a tensor grid
/// around the box whose lines continue the box's side nodes.
///
/// The box's side nodes sit at equal angles seen from the cylinder centre (x = 0.2 + 0.1
/// tan θ), so the ring cells are as close to polar cells as straight sides allow. The
/// radial layers thicken outwards by `grading`; downstream of the box the columns start at
/// the box cells' width and grow by `growth` up to `max_dx`.
///
/// Why the default is what it is (measured with `eulerfsi verify dfg-2d1 --dfg-mesh …`):
/// the point values of the P1disc pressure on the cylinder (Δp) converge at
/// second order, with a constant set by the cells at the two stagnation points. The earlier
/// mesh (8 ring cells in one layer, about `per-side=2,layers=1,left-cols=1,rows-below=1,
/// rows-above=1`) had ring cells 2.5 times longer radially than around, and needed level 5
/// (633k unknowns) for |Δp − ref|/ref ≤ 1e-4. With `per_side = 4` and two layers graded 1.5
/// the cells near the cylinder are close to squares (0.020 × 0.020 inside, 0.03 × 0.05
/// outside) and match the 0.05 cells of the surrounding grid, and level 3 (114k unknowns)
/// meets all three DFG 2D-1 targets. Other gradings move the Δp error through zero (thin
/// inner layers give too high a Δp, thick ones too low), so the level-3 figure of this
/// mesh is partly cancellation; level 4 agrees with the reference to 4e-6.
#[derive(Debug, Clone, PartialEq)]
pub struct DfgChannelMesh {
    pub per_side: usize,
    pub layers: usize,
    pub grading: f64,
    /// Columns between the inflow and the box.
    pub left_cols: usize,
    /// Rows between the lower wall and the box, and between the box and the upper wall.
    pub wall_rows: [usize; 2],
    pub growth: f64,
    pub max_dx: f64,
}

impl Default for DfgChannelMesh {
    fn default() -> Self {
        Self {
            per_side: 4,
            layers: 2,
            grading: 1.5,
            left_cols: 2,
            wall_rows: [2, 2],
            growth: 1.25,
            max_dx: 0.25,
        }
    }
}

impl std::str::FromStr for DfgChannelMesh {
    type Err = GeometryError;
    /// `per-side=4,layers=2,…`: the keys not given keep their defaults.
    fn from_str(text: &str) -> Result<Self, GeometryError> {
        let mut m = Self::default();
        for item in text.split(',').map(str::trim).filter(|t| !t.is_empty()) {
            let (key, value) = item
                .split_once('=')
                .ok_or_else(|| GeometryError::Parameter {
                    what: "DFG mesh item",
                    expected: "key=value",
                    got: format!("{item:?}"),
                })?;
            let bad = |expected: &'static str| GeometryError::Parameter {
                what: "DFG mesh value",
                expected,
                got: format!("{key}={value}"),
            };
            let count = || {
                value
                    .parse::<usize>()
                    .ok()
                    .filter(|&n| n >= 1)
                    .ok_or_else(|| bad("an integer ≥ 1"))
            };
            let real = || {
                value
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v > 0.0)
                    .ok_or_else(|| bad("a positive number"))
            };
            match key {
                "per-side" => m.per_side = count()?,
                "layers" => m.layers = count()?,
                "grading" => m.grading = real()?,
                "left-cols" => m.left_cols = count()?,
                "rows-below" => m.wall_rows[0] = count()?,
                "rows-above" => m.wall_rows[1] = count()?,
                "growth" => m.growth = real()?.max(1.0),
                "max-dx" => m.max_dx = real()?,
                _ => {
                    return Err(GeometryError::Parameter {
                        what: "DFG mesh key",
                        expected: "one of per-side, layers, grading, left-cols, rows-below, \
                                   rows-above, growth, max-dx",
                        got: format!("{key:?}"),
                    })
                }
            }
        }
        Ok(m)
    }
}

impl std::fmt::Display for DfgChannelMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "per-side={},layers={},grading={},left-cols={},rows-below={},rows-above={},\
             growth={},max-dx={}",
            self.per_side,
            self.layers,
            self.grading,
            self.left_cols,
            self.wall_rows[0],
            self.wall_rows[1],
            self.growth,
            self.max_dx
        )
    }
}

impl DfgChannelMesh {
    /// The angular size of the cells on the cylinder at refinement level `level`, the h of
    /// the DFG tables.
    pub fn h_cylinder(&self, level: usize) -> f64 {
        2.0 * std::f64::consts::PI * 0.05 / (4 * self.per_side) as f64 / (1 << level) as f64
    }

    pub fn build(&self) -> Result<QuadMesh, MeshError> {
        use std::f64::consts::FRAC_PI_2;
        let (cx, cy, r, a) = (0.2, 0.2, 0.05, 0.1);
        let n = self.per_side.max(1);
        let side: Vec<f64> = (0..=n)
            .map(|k| a * (-std::f64::consts::FRAC_PI_4 + FRAC_PI_2 * k as f64 / n as f64).tan())
            .collect();
        let uniform = |lo: f64, hi: f64, m: usize| -> Vec<f64> {
            (0..m)
                .map(|k| lo + (hi - lo) * k as f64 / m as f64)
                .collect()
        };
        // x-lines: inflow columns, the box, then graded columns to the outflow
        let mut xs = uniform(0.0, cx - a, self.left_cols.max(1));
        xs.extend(side.iter().map(|t| cx + t));
        let x_box_end = cx + a;
        let mut dx = 2.0 * a / n as f64;
        let mut downstream = vec![];
        let mut x = x_box_end;
        while x < 2.2 - 1e-9 {
            x += dx;
            downstream.push(x);
            dx = (dx * self.growth).min(self.max_dx);
        }
        // stretch the downstream columns so that the last line is the outflow
        let stretch = (2.2 - x_box_end) / (x - x_box_end);
        xs.extend(
            downstream
                .iter()
                .map(|x| x_box_end + (x - x_box_end) * stretch),
        );
        let mut ys = uniform(0.0, cy - a, self.wall_rows[0].max(1));
        ys.extend(side.iter().map(|t| cy + t));
        ys.pop();
        ys.extend(uniform(cy + a, 0.41, self.wall_rows[1].max(1)));
        ys.push(0.41);
        let (nx, ny) = (xs.len(), ys.len());
        let mut vertices = Vec::new();
        for &y in &ys {
            for &x in &xs {
                vertices.push([x, y]);
            }
        }
        let grid = |i: usize, j: usize| j * nx + i;
        let i0 = self.left_cols.max(1);
        let j0 = self.wall_rows[0].max(1);
        let in_box = |i: usize, j: usize| (i0..i0 + n).contains(&i) && (j0..j0 + n).contains(&j);
        let mut cells = Vec::new();
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                if !in_box(i, j) {
                    cells.push([
                        grid(i, j),
                        grid(i + 1, j),
                        grid(i + 1, j + 1),
                        grid(i, j + 1),
                    ]);
                }
            }
        }
        // the box boundary counter-clockwise from its lower right corner
        let mut box_pts = Vec::with_capacity(4 * n);
        box_pts.extend((0..n).map(|k| grid(i0 + n, j0 + k)));
        box_pts.extend((0..n).map(|k| grid(i0 + n - k, j0 + n)));
        box_pts.extend((0..n).map(|k| grid(i0, j0 + n - k)));
        box_pts.extend((0..n).map(|k| grid(i0 + k, j0)));
        let m = self.layers.max(1);
        let thickness: Vec<f64> = (0..m).map(|j| self.grading.powi(j as i32)).collect();
        let total: f64 = thickness.iter().sum();
        // rings[l][k]: vertex of layer line l (0 = circle, m = box) at angular position k
        let mut rings: Vec<Vec<usize>> = Vec::with_capacity(m + 1);
        let mut frac = 0.0;
        for l in 0..m {
            let mut ring = Vec::with_capacity(4 * n);
            for &b in &box_pts {
                let pb = vertices[b];
                let theta = (pb[1] - cy).atan2(pb[0] - cx);
                let pc = [cx + r * theta.cos(), cy + r * theta.sin()];
                vertices.push([
                    pc[0] + frac * (pb[0] - pc[0]),
                    pc[1] + frac * (pb[1] - pc[1]),
                ]);
                ring.push(vertices.len() - 1);
            }
            rings.push(ring);
            frac += thickness[l] / total;
        }
        rings.push(box_pts);
        let na = 4 * n;
        for l in 0..m {
            for k in 0..na {
                let k1 = (k + 1) % na;
                cells.push([rings[l][k], rings[l + 1][k], rings[l + 1][k1], rings[l][k1]]);
            }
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
        for k in 0..na {
            bnd.push(([rings[0][k], rings[0][(k + 1) % na]], 3));
        }
        compact(vertices, cells, parts, &bnd)
    }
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
    use crate::fem::mesh::signed_area;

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
        assert_eq!(coarse.n_cells(), 160);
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

    #[test]
    fn dfg_mesh_text_form_round_trips_and_bad_keys_are_named() {
        let m: DfgChannelMesh = "per-side=8,layers=3".parse().unwrap();
        assert_eq!((m.per_side, m.layers, m.grading), (8, 3, 1.5));
        let back: DfgChannelMesh = m.to_string().parse().unwrap();
        assert_eq!(back, m);
        let err = "per-sides=4".parse::<DfgChannelMesh>().unwrap_err();
        assert!(err.to_string().contains("per-sides"), "{err}");
        let err = "layers=0".parse::<DfgChannelMesh>().unwrap_err();
        assert!(err.to_string().contains("layers=0"), "{err}");
        // every member of the family is a valid mesh whose cylinder has 4·per_side edges
        for text in ["per-side=2,layers=1", "per-side=6,layers=3,grading=1.2"] {
            let m: DfgChannelMesh = text.parse().unwrap();
            let mesh = m.build().unwrap();
            let cyl = mesh.boundary_part("cylinder").unwrap();
            let n = mesh
                .edge_boundary
                .iter()
                .filter(|b| **b == Some(cyl))
                .count();
            assert_eq!(n, 4 * m.per_side, "{text}");
        }
    }
}
