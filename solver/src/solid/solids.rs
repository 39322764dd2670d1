//! Several solids in one level set: per-solid shape (area, centroid, Taylor deformation,
//! radius deviation) and the closest approach of their interfaces.
//!
//! All disks share one φ (the signed distance to their union, thesis §3.1), so a solid is a
//! connected component of {φ < 0}. The components are found from the interface: each closed
//! zero-level polyline ([`interface_polylines`]) bounds one solid. The sub-grid marching
//! squares of the polylines resolves two interfaces closer than a cell (they stay two curves
//! while φ > 0 somewhere between them on the sub-grid), which a connectivity of cut cells
//! would not: two solids in neighbouring cells would merge. The area integrals stay the
//! accurate sub-cell ones of [`crate::solid::interface::solid_moments`]: every cell's
//! moments go to the curve around its own solid centroid (point in polygon, else the
//! nearest curve within the cell's size), so a solid's area is as accurate as the total;
//! only a cell that holds pieces of two solids gives all of it to one (their interfaces
//! then meet within a cell). Solid that no closed curve bounds (a piece cut open by the
//! domain boundary) belongs to no disk.
//!
//! Which component is which disk: the nearest to the disk's last known centroid (disk
//! centres at the start), the largest components first and one component per disk. This
//! follows solids that pass each other (two-balls-shear, couette-race) as long as a step
//! moves a centroid by less than half the distance between them. A disk with no component
//! (merged with another, or gone) has no shape (NaN) until it reappears.
//!
//! Limitation: a solid across a periodic seam is cut into two open pieces by the polylines
//! (their points are where each cell is) and has no closed curve; it is then measured as
//! nothing until it is back inside.

use crate::fem::dofmap::DofMap;
use crate::fem::mesh::QuadMesh;
use crate::fem::quadrature::gauss_legendre;
use crate::solid::interface::{
    cell_moments, interface_polylines, moments_from_sums, shape_measures, AreaQuadrature,
    CellLevelSet, Polyline, SolidMoments,
};
use crate::solid::level_set::Disk;

/// The shape of one solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolidPart {
    pub area: f64,
    pub centroid: [f64; 2],
    /// Taylor deformation of the equivalent ellipse, from the second moments.
    pub taylor_d: f64,
    /// max | |x − centroid| − r0 | over its interface curve, r0 its disk's initial radius.
    pub radius_deviation: f64,
}

/// The solids of a level set, disk by disk.
#[derive(Debug, Clone, PartialEq)]
pub struct SolidsShape {
    /// One entry per disk, in the order of the disks (None: no component found for it).
    pub parts: Vec<Option<SolidPart>>,
    /// The smallest distance between the interface curves of two different disks (NaN
    /// with fewer than two disks found).
    pub min_gap: f64,
    /// Closed interface curves found.
    pub curves: usize,
}

/// Follows each disk's solid through a run (see the module documentation).
#[derive(Debug, Clone)]
pub struct SolidTracker {
    radii: Vec<f64>,
    last: Vec<[f64; 2]>,
    /// Sub-grid of a cut cell for the interface curves.
    pub subdivisions: usize,
}

/// Whether `p` is inside the closed polygon `line` (crossing number).
fn inside(line: &Polyline, p: [f64; 2]) -> bool {
    let pts = &line.points;
    let n = pts.len();
    let mut odd = false;
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if x > p[0] {
                odd = !odd;
            }
        }
    }
    odd
}

fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * d[0]).hypot(p[1] - a[1] - t * d[1])
}

/// The largest distance between two vertices of a cell.
fn cell_diameter(nodes: &[[f64; 2]; 9]) -> f64 {
    let d = |a: usize, b: usize| (nodes[a][0] - nodes[b][0]).hypot(nodes[a][1] - nodes[b][1]);
    d(0, 2).max(d(1, 3))
}

/// Distance from `p` to the closed polygon `line`.
fn distance_to(line: &Polyline, p: [f64; 2]) -> f64 {
    let n = line.points.len();
    (0..n)
        .map(|i| point_segment_distance(p, line.points[i], line.points[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}

/// The smallest distance between two closed polygons (vertex to edge both ways; O(n·m),
/// a few hundred points each).
pub fn curve_distance(a: &Polyline, b: &Polyline) -> f64 {
    let one_way = |x: &Polyline, y: &Polyline| {
        x.points
            .iter()
            .map(|&p| distance_to(y, p))
            .fold(f64::INFINITY, f64::min)
    };
    one_way(a, b).min(one_way(b, a))
}

impl SolidTracker {
    pub fn new(disks: &[Disk], subdivisions: usize) -> Self {
        Self {
            radii: disks.iter().map(|d| d.radius).collect(),
            last: disks.iter().map(|d| d.centre).collect(),
            subdivisions,
        }
    }

    /// Measures every disk's solid in the nodal level set `phi` and remembers the
    /// centroids for the next call.
    pub fn measure(&mut self, mesh: &QuadMesh, dofs: &DofMap, phi: &[f64]) -> SolidsShape {
        let curves: Vec<Polyline> = interface_polylines(mesh, dofs, phi, self.subdivisions)
            .into_iter()
            .filter(|l| l.closed && l.points.len() >= 3)
            .collect();
        // the cells' moment sums, each to the curve around its solid
        let quad = AreaQuadrature::default();
        let (gx, gw) = gauss_legendre(quad.points.max(1));
        let mut sums = vec![[0.0; 6]; curves.len()];
        if !curves.is_empty() {
            for c in 0..mesh.n_cells() {
                let cell = CellLevelSet::new(mesh, dofs, phi, c);
                let m = cell_moments(&cell, quad, &gx, &gw);
                if m[0] <= 0.0 {
                    continue;
                }
                let x = [m[1] / m[0], m[2] / m[0]];
                // a sliver of solid between a chord of the polygon and the curve lies just
                // outside the polygon: the nearest curve within the cell's size takes it;
                // solid farther from every closed curve is a piece cut open by the boundary
                let k = curves.iter().position(|l| inside(l, x)).or_else(|| {
                    let size = cell_diameter(&cell.nodes);
                    (0..curves.len())
                        .map(|i| (i, distance_to(&curves[i], x)))
                        .filter(|&(_, d)| d <= size)
                        .min_by(|a, b| a.1.total_cmp(&b.1))
                        .map(|(i, _)| i)
                });
                let Some(k) = k else {
                    continue;
                };
                for (s, v) in sums[k].iter_mut().zip(m) {
                    *s += v;
                }
            }
        }
        let moments: Vec<SolidMoments> = sums.iter().map(moments_from_sums).collect();
        // components to disks: the largest first, each to the nearest free disk
        let mut order: Vec<usize> = (0..curves.len()).collect();
        order.sort_by(|&i, &j| moments[j].area.total_cmp(&moments[i].area));
        let mut parts: Vec<Option<SolidPart>> = vec![None; self.radii.len()];
        let mut curve_of: Vec<Option<usize>> = vec![None; self.radii.len()];
        for k in order {
            let m = &moments[k];
            if m.area <= 0.0 {
                continue;
            }
            let dist =
                |d: usize| (self.last[d][0] - m.centroid[0]).hypot(self.last[d][1] - m.centroid[1]);
            let Some(d) = (0..parts.len())
                .filter(|&d| parts[d].is_none())
                .min_by(|&i, &j| dist(i).total_cmp(&dist(j)))
            else {
                break;
            };
            curve_of[d] = Some(k);
            let shape = shape_measures(&curves[k], self.radii[d]);
            parts[d] = Some(SolidPart {
                area: m.area,
                centroid: m.centroid,
                taylor_d: m.taylor_d(),
                radius_deviation: shape.map_or(f64::NAN, |s| s.max_radius_deviation),
            });
        }
        for (d, p) in parts.iter().enumerate() {
            if let Some(p) = p {
                self.last[d] = p.centroid;
            }
        }
        // between the disks' own curves: a stray closed curve (an intrusion of φ < 0 from
        // the boundary) is counted in `curves`, not taken for a solid
        let own: Vec<usize> = curve_of.iter().flatten().copied().collect();
        let mut min_gap = f64::NAN;
        for (n, &i) in own.iter().enumerate() {
            for &j in &own[n + 1..] {
                let g = curve_distance(&curves[i], &curves[j]);
                min_gap = if min_gap.is_nan() { g } else { min_gap.min(g) };
            }
        }
        SolidsShape {
            parts,
            min_gap,
            curves: curves.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::dofmap::FieldSet;
    use crate::solid::interface::{solid_moments, AreaQuadrature};
    use crate::solid::level_set::signed_distance_to_disks;

    /// Two disks r = 0.25 on [−2, 2] × [−1, 1], 0.1 apart (less than a cell at level 4,
    /// h = 0.125): two solids, each with the area of the sub-cell integration of its own,
    /// summing to the total exactly, centroids at the centres, and the gap to 1 %; then two
    /// disks that pass each other keep their numbers.
    #[test]
    fn two_close_disks_are_measured_apart_and_followed_when_they_pass_each_other() {
        let mesh = QuadMesh::rectangle([-2.0, 2.0], [-1.0, 1.0], 2, 1).refined(4);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let disks = [
            Disk {
                centre: [-0.3, 0.05],
                radius: 0.25,
            },
            Disk {
                centre: [0.3, -0.05],
                radius: 0.25,
            },
        ];
        let phi: Vec<f64> = dofs
            .q2_coords
            .iter()
            .map(|&p| signed_distance_to_disks(p, &disks))
            .collect();
        let mut tracker = SolidTracker::new(&disks, 4);
        let s = tracker.measure(&mesh, &dofs, &phi);
        assert_eq!(s.curves, 2);
        let total = solid_moments(&mesh, &dofs, &phi, AreaQuadrature::default()).area;
        let [a, b] = [s.parts[0].unwrap(), s.parts[1].unwrap()];
        assert!((a.area + b.area - total).abs() < 1e-12 * total);
        let exact = std::f64::consts::PI * 0.0625;
        for (p, d) in [(a, disks[0]), (b, disks[1])] {
            assert!((p.area - exact).abs() < 2e-3 * exact, "{p:?}");
            let off = (p.centroid[0] - d.centre[0]).hypot(p.centroid[1] - d.centre[1]);
            assert!(off < 1e-3, "{p:?}");
            assert!(p.radius_deviation < 0.01, "{p:?}");
        }
        let gap = 0.6f64.hypot(0.1) - 0.5;
        assert!(
            (s.min_gap - gap).abs() < 0.01 * gap,
            "{} vs {gap}",
            s.min_gap
        );

        // two disks that pass each other (y = ±0.3, moving ∓ in x by 0.1 per call, the
        // centroids' x order swaps): each keeps its number
        let mut tracker = SolidTracker::new(&disks, 4);
        for k in 0..=12 {
            let x = -0.6 + 0.1 * k as f64;
            let passing = [
                Disk {
                    centre: [x, 0.3],
                    radius: 0.25,
                },
                Disk {
                    centre: [-x, -0.3],
                    radius: 0.25,
                },
            ];
            let phi: Vec<f64> = dofs
                .q2_coords
                .iter()
                .map(|&p| signed_distance_to_disks(p, &passing))
                .collect();
            let s = tracker.measure(&mesh, &dofs, &phi);
            for (p, d) in s.parts.iter().zip(&passing) {
                let c = p.unwrap().centroid;
                let off = (c[0] - d.centre[0]).hypot(c[1] - d.centre[1]);
                assert!(off < 2e-3, "step {k}: {c:?} vs {:?}", d.centre);
            }
        }
    }
}
