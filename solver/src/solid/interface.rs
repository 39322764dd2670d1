//! The interface Γ = {φ = 0} of a Q2 level set and what is measured on it (thesis ch. 3,
//! SPEC §3): the zero-level segments of the cut cells, the interface as polylines, the area
//! and centroid of the solid {φ < 0} integrated on the Q2 field, and shape measures.
//!
//! Sign convention (the thesis', SPEC §3): φ < 0 inside the solid, so solid = {φ < 0} and
//! its area is ∫ H(−φ).
//!
//! Everything here works on the *nodal* values of φ, one per Q2 node of the mesh (see
//! [`crate::solid::level_set::phi_nodal`] to take them out of a multi-field vector), and evaluates
//! the biquadratic field cell by cell in the reference square [−1, 1]², mapped by the cell's
//! Q2 geometry (`QuadMesh::cell_geometry`).
//!
//! * Segments: marching squares on an n × n sub-grid of each cell whose sampled values change
//!   sign (thesis §3.3.1: "mark the interface elements and the edges with a change of sign").
//!   The crossing on a sub-edge is the root of the Q2 polynomial along that edge (regula
//!   falsi, Illinois variant), not a linear interpolation, so every segment end lies on the
//!   discrete interface to round-off; only the chord between two ends is an approximation.
//!   Each segment is oriented with the solid on its left, so joined polylines run
//!   counter-clockwise around the solid.
//! * Area: adaptive quadtree subdivision of the reference square of each cell; sub-squares
//!   that the sampled values show to be entirely inside or outside get a Gauss rule, the
//!   cut ones at the finest depth are integrated as "height functions" (along the direction
//!   in which φ varies most, the negative part of each Gauss line is found by root finding
//!   and integrated with Gauss points). This is high-order accurate for a smooth interface,
//!   so the area error is that of the Q2 field itself, not of the measurement (unlike the
//!   thesis' Table 4.1, measured by ParaView).
//! * Shape measures: from a closed polyline as a polygon (exact polygon moments by Green's
//!   theorem), see [`ShapeMeasures`].

use std::collections::HashMap;

use crate::fem::cell_map::map_point;
use crate::fem::dofmap::DofMap;
use crate::fem::element::q2;
use crate::fem::mesh::QuadMesh;
use crate::fem::quadrature::gauss_legendre;

/// The Q2 level set restricted to one cell: the cell's geometry nodes and its 9 values.
#[derive(Debug, Clone, Copy)]
pub struct CellLevelSet {
    pub nodes: [[f64; 2]; 9],
    pub phi: [f64; 9],
}

impl CellLevelSet {
    /// The restriction to cell `c` of the nodal field `phi` (one value per Q2 node).
    pub fn new(mesh: &QuadMesh, dofs: &DofMap, phi: &[f64], c: usize) -> Self {
        let nodes = mesh.cell_geometry(c);
        let mut v = [0.0; 9];
        for (a, &n) in dofs.cell_q2_nodes[c].iter().enumerate() {
            v[a] = phi[n];
        }
        Self { nodes, phi: v }
    }

    /// φ at reference point `s`.
    #[inline]
    pub fn value(&self, s: [f64; 2]) -> f64 {
        let v = q2::values(s);
        (0..9).map(|a| v[a] * self.phi[a]).sum()
    }

    /// φ and its reference gradient (∂/∂s, ∂/∂t) at `s`.
    #[inline]
    pub fn value_and_ref_gradient(&self, s: [f64; 2]) -> (f64, [f64; 2]) {
        let v = q2::values(s);
        let g = q2::gradients(s);
        let mut out = (0.0, [0.0; 2]);
        for a in 0..9 {
            out.0 += v[a] * self.phi[a];
            out.1[0] += g[a][0] * self.phi[a];
            out.1[1] += g[a][1] * self.phi[a];
        }
        out
    }

    /// The physical gradient ∇φ at reference point `s`.
    pub fn gradient(&self, s: [f64; 2]) -> [f64; 2] {
        let (_, _, grad) = map_point(&self.nodes, &q2::values(s), &q2::gradients(s));
        let mut g = [0.0; 2];
        for a in 0..9 {
            g[0] += grad[a][0] * self.phi[a];
            g[1] += grad[a][1] * self.phi[a];
        }
        g
    }

    /// Physical point and |det J| at reference point `s`.
    #[inline]
    pub fn map(&self, s: [f64; 2]) -> ([f64; 2], f64) {
        let (x, det, _) = map_point(&self.nodes, &q2::values(s), &q2::gradients(s));
        (x, det)
    }

    /// The root of φ on the reference segment a → b, given φ(a) = fa, φ(b) = fb of
    /// opposite sign (fa < 0 ≤ fb or fb < 0 ≤ fa): regula falsi with the Illinois
    /// modification, which converges superlinearly on the quadratic-along-a-line Q2 trace.
    pub fn root_on_segment(&self, a: [f64; 2], b: [f64; 2], fa: f64, fb: f64) -> [f64; 2] {
        let at = |t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        let (mut t0, mut t1, mut f0, mut f1) = (0.0, 1.0, fa, fb);
        if f0 == 0.0 {
            return a;
        }
        if f1 == 0.0 {
            return b;
        }
        let mut side = 0i8;
        let mut t = 0.5;
        for _ in 0..60 {
            t = (t0 * f1 - t1 * f0) / (f1 - f0);
            let f = self.value(at(t));
            if f == 0.0 || (t1 - t0).abs() < 1e-15 {
                break;
            }
            if (f < 0.0) == (f1 < 0.0) {
                t1 = t;
                f1 = f;
                if side == -1 {
                    f0 *= 0.5;
                }
                side = -1;
            } else {
                t0 = t;
                f0 = f;
                if side == 1 {
                    f1 *= 0.5;
                }
                side = 1;
            }
            if f.abs() < 1e-15 * (fa.abs() + fb.abs()) {
                break;
            }
        }
        at(t)
    }
}

/// One piece of the zero level set, oriented with the solid {φ < 0} on its left.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub cell: usize,
    /// The ends in the reference square of `cell`.
    pub ref_a: [f64; 2],
    pub ref_b: [f64; 2],
}

impl Segment {
    pub fn length(&self) -> f64 {
        (self.b[0] - self.a[0]).hypot(self.b[1] - self.a[1])
    }

    /// Distance from `p` to the segment.
    #[inline]
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.closest(p).0
    }

    /// Distance from `p` to the segment and the parameter t ∈ [0, 1] of the closest point.
    #[inline]
    pub fn closest(&self, p: [f64; 2]) -> (f64, f64) {
        let d = [self.b[0] - self.a[0], self.b[1] - self.a[1]];
        let w = [p[0] - self.a[0], p[1] - self.a[1]];
        let dd = d[0] * d[0] + d[1] * d[1];
        let t = if dd > 0.0 {
            ((w[0] * d[0] + w[1] * d[1]) / dd).clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((w[0] - t * d[0]).hypot(w[1] - t * d[1]), t)
    }
}

impl CellLevelSet {
    /// The point of the discrete interface {φ_h = 0} of this cell closest to `p`, found
    /// from the reference point `s0` (e.g. the closest point of a zero-level chord) by
    /// iterating a Newton step onto φ_h = 0 along ∇φ together with a step along the tangent
    /// towards p; None when it does not converge or leaves the neighbourhood of the cell
    /// (|s| > 1.5, where the polynomial is no longer this cell's field).
    pub fn foot_point(&self, p: [f64; 2], s0: [f64; 2]) -> Option<[f64; 2]> {
        let mut s = s0;
        for _ in 0..20 {
            let v = q2::values(s);
            let rg = q2::gradients(s);
            let (x, _, grad) = map_point(&self.nodes, &v, &rg);
            let mut phi = 0.0;
            let mut g = [0.0; 2];
            let mut jac = [[0.0; 2]; 2];
            for a in 0..9 {
                phi += v[a] * self.phi[a];
                g[0] += grad[a][0] * self.phi[a];
                g[1] += grad[a][1] * self.phi[a];
                for i in 0..2 {
                    jac[i][0] += self.nodes[a][i] * rg[a][0];
                    jac[i][1] += self.nodes[a][i] * rg[a][1];
                }
            }
            let gg = g[0] * g[0] + g[1] * g[1];
            if gg.is_nan() || gg <= 0.0 {
                return None;
            }
            let gn = gg.sqrt();
            let t = [-g[1] / gn, g[0] / gn];
            let along = (p[0] - x[0]) * t[0] + (p[1] - x[1]) * t[1];
            let dx = [
                -phi * g[0] / gg + along * t[0],
                -phi * g[1] / gg + along * t[1],
            ];
            let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
            let ds = [
                (jac[1][1] * dx[0] - jac[0][1] * dx[1]) / det,
                (-jac[1][0] * dx[0] + jac[0][0] * dx[1]) / det,
            ];
            s = [s[0] + ds[0], s[1] + ds[1]];
            if !(s[0].abs() <= 1.5 && s[1].abs() <= 1.5) {
                return None;
            }
            if ds[0].abs() + ds[1].abs() < 1e-13 {
                let v = q2::values(s);
                let (x, _, _) = map_point(&self.nodes, &v, &q2::gradients(s));
                return Some(x);
            }
        }
        None
    }
}

/// Whether the sampled values of a cell show a sign change (φ < 0 against φ ≥ 0).
fn has_sign_change(values: &[f64]) -> bool {
    let neg = values.iter().filter(|v| **v < 0.0).count();
    neg != 0 && neg != values.len()
}

/// The zero-level segments of the nodal Q2 field `phi`: marching squares on an
/// `subdivisions` × `subdivisions` sub-grid of every cell (thesis §3.3.1), crossings at the
/// exact roots of the Q2 field on the sub-edges. A saddle sub-square (four crossings) is
/// resolved by the sign at its centre.
pub fn zero_level_segments(
    mesh: &QuadMesh,
    dofs: &DofMap,
    phi: &[f64],
    subdivisions: usize,
) -> Vec<Segment> {
    let n = subdivisions.max(1);
    let mut out = Vec::new();
    let grid = |i: usize| -1.0 + 2.0 * i as f64 / n as f64;
    let mut values = vec![0.0; (n + 1) * (n + 1)];
    for c in 0..mesh.n_cells() {
        let cell = CellLevelSet::new(mesh, dofs, phi, c);
        for j in 0..=n {
            for i in 0..=n {
                values[j * (n + 1) + i] = cell.value([grid(i), grid(j)]);
            }
        }
        if !has_sign_change(&values) {
            continue;
        }
        let id = |i: usize, j: usize| j * (n + 1) + i;
        for j in 0..n {
            for i in 0..n {
                // corners c0 (i,j), c1 (i+1,j), c2 (i+1,j+1), c3 (i,j+1)
                let corners = [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
                let f = corners.map(|k| values[k]);
                let inside = f.map(|v| v < 0.0);
                if inside.iter().all(|&b| b) || inside.iter().all(|&b| !b) {
                    continue;
                }
                let point = |k: usize| [grid(k % (n + 1)), grid(k / (n + 1))];
                // crossing on edge e (corners e, e+1): root computed from the smaller global
                // sub-grid index so the two sub-squares sharing the edge get the same point
                let crossing = |e: usize| -> Option<[f64; 2]> {
                    let (p, q) = (corners[e], corners[(e + 1) % 4]);
                    if (values[p] < 0.0) == (values[q] < 0.0) {
                        return None;
                    }
                    let (p, q) = if p < q { (p, q) } else { (q, p) };
                    Some(cell.root_on_segment(point(p), point(q), values[p], values[q]))
                };
                let cross: Vec<(usize, [f64; 2])> =
                    (0..4).filter_map(|e| crossing(e).map(|x| (e, x))).collect();
                let mut pairs: Vec<([f64; 2], [f64; 2])> = Vec::with_capacity(2);
                if cross.len() == 2 {
                    pairs.push((cross[0].1, cross[1].1));
                } else if cross.len() == 4 {
                    let centre = [0.5 * (grid(i) + grid(i + 1)), 0.5 * (grid(j) + grid(j + 1))];
                    let centre_inside = cell.value(centre) < 0.0;
                    if centre_inside == inside[0] {
                        pairs.push((cross[0].1, cross[1].1));
                        pairs.push((cross[2].1, cross[3].1));
                    } else {
                        pairs.push((cross[3].1, cross[0].1));
                        pairs.push((cross[1].1, cross[2].1));
                    }
                }
                for (ra, rb) in pairs {
                    let seg = oriented_segment(&cell, ra, rb, 2.0 / n as f64);
                    if let Some(mut s) = seg {
                        s.cell = c;
                        out.push(s);
                    }
                }
            }
        }
    }
    out
}

/// Maps a reference segment to physical coordinates with the solid on its left (the test
/// is done in the reference square: the cell map preserves orientation). Degenerate
/// segments (both ends at one point) are dropped.
fn oriented_segment(
    cell: &CellLevelSet,
    ra: [f64; 2],
    rb: [f64; 2],
    sub_h: f64,
) -> Option<Segment> {
    let d = [rb[0] - ra[0], rb[1] - ra[1]];
    let len = d[0].hypot(d[1]);
    if len < 1e-12 * sub_h {
        return None;
    }
    let mid = [0.5 * (ra[0] + rb[0]), 0.5 * (ra[1] + rb[1])];
    let (_, g) = cell.value_and_ref_gradient(mid);
    // left normal (−d_y, d_x); the solid (φ < 0) is on the left when ∇φ points right
    let left_dot_grad = -d[1] * g[0] + d[0] * g[1];
    let (ra, rb) = if left_dot_grad <= 0.0 {
        (ra, rb)
    } else {
        (rb, ra)
    };
    Some(Segment {
        a: cell.map(ra).0,
        b: cell.map(rb).0,
        cell: 0,
        ref_a: ra,
        ref_b: rb,
    })
}

/// A piece of the interface as a chain of points; `closed` when the last point joins the
/// first (the first point is then not repeated).
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    pub points: Vec<[f64; 2]>,
    pub closed: bool,
}

impl Polyline {
    /// Length of the chain (including the closing edge of a closed curve).
    pub fn length(&self) -> f64 {
        self.edges()
            .map(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1]))
            .sum()
    }

    fn edges(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        let n = self.points.len();
        let m = if self.closed { n } else { n.saturating_sub(1) };
        (0..m).map(move |i| (self.points[i], self.points[(i + 1) % n]))
    }
}

/// Joins oriented segments end to start into polylines. Ends are matched within a
/// tolerance `tol` (a segment end computed in two neighbouring cells agrees only to
/// round-off); a chain that returns to its start is closed, one that reaches the domain
/// boundary (or an unmatched end) stays open.
pub fn join_segments(segments: &[Segment], tol: f64) -> Vec<Polyline> {
    let key = |p: [f64; 2]| ((p[0] / tol).round() as i64, (p[1] / tol).round() as i64);
    let mut starts: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (k, s) in segments.iter().enumerate() {
        starts.entry(key(s.a)).or_default().push(k);
    }
    let mut used = vec![false; segments.len()];
    let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).abs() <= tol && (p[1] - q[1]).abs() <= tol;
    // the unused segment starting at p, searching the neighbouring keys too
    let find_next = |p: [f64; 2], used: &[bool]| -> Option<usize> {
        let (kx, ky) = key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(list) = starts.get(&(kx + dx, ky + dy)) {
                    for &k in list {
                        if !used[k] && close(segments[k].a, p) {
                            return Some(k);
                        }
                    }
                }
            }
        }
        None
    };
    // chains that end on the domain boundary must start at a segment nobody ends at
    let mut has_predecessor = vec![false; segments.len()];
    let none_used = vec![false; segments.len()];
    for s in segments {
        if let Some(k) = find_next(s.b, &none_used) {
            has_predecessor[k] = true;
        }
    }
    let mut order: Vec<usize> = (0..segments.len())
        .filter(|&k| !has_predecessor[k])
        .collect();
    order.extend((0..segments.len()).filter(|&k| has_predecessor[k]));
    let mut lines = Vec::new();
    for first in order {
        if used[first] {
            continue;
        }
        used[first] = true;
        let start = segments[first].a;
        let mut points = vec![start, segments[first].b];
        let mut end = segments[first].b;
        let mut closed = false;
        loop {
            if points.len() > 2 && close(end, start) {
                points.pop();
                closed = true;
                break;
            }
            match find_next(end, &used) {
                Some(k) => {
                    used[k] = true;
                    end = segments[k].b;
                    points.push(end);
                }
                None => break,
            }
        }
        lines.push(Polyline { points, closed });
    }
    lines
}

/// The zero level set of the nodal field `phi` as polylines in physical coordinates, from
/// the segments of an `subdivisions` × `subdivisions` sub-grid of each cut cell.
pub fn interface_polylines(
    mesh: &QuadMesh,
    dofs: &DofMap,
    phi: &[f64],
    subdivisions: usize,
) -> Vec<Polyline> {
    let segments = zero_level_segments(mesh, dofs, phi, subdivisions);
    let tol = 1e-9 * mesh.h_max();
    join_segments(&segments, tol)
}

/// Area, first and second moments of the solid {φ < 0}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolidMoments {
    /// ∫ H(−φ) dx
    pub area: f64,
    /// ∫ x H(−φ) dx / area (NaN when the area is zero)
    pub centroid: [f64; 2],
    /// The central second moments ∫ (x − c)(x − c)ᵀ H(−φ) dx / area as (xx, xy, yy).
    pub second_moments: [f64; 3],
}

impl SolidMoments {
    /// Taylor deformation (L − B)/(L + B) of the solid's equivalent ellipse (see
    /// [`ShapeMeasures`]), from the area integrals: a smooth function of the nodal φ, unlike
    /// the same measure of an extracted polygon, whose vertices jump between sub-cell edges.
    pub fn taylor_d(&self) -> f64 {
        let [cxx, cxy, cyy] = self.second_moments;
        let (l, b, _) = equivalent_ellipse(self.area, cxx, cxy, cyy);
        (l - b) / (l + b)
    }
}

/// The semi-axes L ≥ B and the inclination of the long axis of the ellipse with area `area`
/// and central second moments (per unit area) `cxx`, `cxy`, `cyy`: L/B = √(λ_max/λ_min) of
/// the moment tensor, π L B = |area|.
fn equivalent_ellipse(area: f64, cxx: f64, cxy: f64, cyy: f64) -> (f64, f64, f64) {
    let mean = 0.5 * (cxx + cyy);
    let disc = (0.25 * (cxx - cyy).powi(2) + cxy * cxy).sqrt();
    let (l1, l2) = (mean + disc, (mean - disc).max(0.0));
    let ratio = (l1 / l2.max(f64::MIN_POSITIVE)).sqrt();
    let b_axis = (area.abs() / (std::f64::consts::PI * ratio)).sqrt();
    let angle = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    (ratio * b_axis, b_axis, angle)
}

/// How the area integral is refined in cut cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaQuadrature {
    /// Quadtree depth of the subdivision of a cut cell's reference square.
    pub depth: usize,
    /// Gauss points per direction on each sub-square and per height-function line.
    pub points: usize,
}

impl Default for AreaQuadrature {
    fn default() -> Self {
        Self {
            depth: 2,
            points: 5,
        }
    }
}

/// ∫ H(−φ), ∫ x H(−φ) and ∫ x xᵀ H(−φ) over the mesh for the nodal Q2 field `phi`
/// (SPEC §3).
pub fn solid_moments(
    mesh: &QuadMesh,
    dofs: &DofMap,
    phi: &[f64],
    quad: AreaQuadrature,
) -> SolidMoments {
    let (gx, gw) = gauss_legendre(quad.points.max(1));
    let mut acc = [0.0; MOMENTS];
    for c in 0..mesh.n_cells() {
        let cell = CellLevelSet::new(mesh, dofs, phi, c);
        integrate_square(&cell, [-1.0, -1.0], 2.0, quad.depth, &gx, &gw, &mut acc);
    }
    let area = acc[0];
    let c = [acc[1] / area, acc[2] / area];
    SolidMoments {
        area,
        centroid: c,
        second_moments: [
            acc[3] / area - c[0] * c[0],
            acc[4] / area - c[0] * c[1],
            acc[5] / area - c[1] * c[1],
        ],
    }
}

/// The integrands of [`solid_moments`]: 1, x, y, x², xy, y².
const MOMENTS: usize = 6;

/// ∫ (1, x, y, x², xy, y²) H(−φ) over one cell (the sums [`solid_moments`] adds up), with
/// the Gauss rule `gx`, `gw` of `quad.points` points.
pub(crate) fn cell_moments(
    cell: &CellLevelSet,
    quad: AreaQuadrature,
    gx: &[f64],
    gw: &[f64],
) -> [f64; MOMENTS] {
    let mut acc = [0.0; MOMENTS];
    integrate_square(cell, [-1.0, -1.0], 2.0, quad.depth, gx, gw, &mut acc);
    acc
}

/// The moments of a solid from its sums ∫ (1, x, y, x², xy, y²) H(−φ).
pub(crate) fn moments_from_sums(acc: &[f64; MOMENTS]) -> SolidMoments {
    let area = acc[0];
    let c = [acc[1] / area, acc[2] / area];
    SolidMoments {
        area,
        centroid: c,
        second_moments: [
            acc[3] / area - c[0] * c[0],
            acc[4] / area - c[0] * c[1],
            acc[5] / area - c[1] * c[1],
        ],
    }
}

#[inline]
fn add_moments(acc: &mut [f64; MOMENTS], w: f64, x: [f64; 2]) {
    acc[0] += w;
    acc[1] += w * x[0];
    acc[2] += w * x[1];
    acc[3] += w * x[0] * x[0];
    acc[4] += w * x[0] * x[1];
    acc[5] += w * x[1] * x[1];
}

/// Adds ∫ (1, x, y, x², xy, y²) H(−φ) over the reference sub-square
/// [s0, s0 + side] × [t0, t0 + side] of `cell` to `acc`.
fn integrate_square(
    cell: &CellLevelSet,
    lo: [f64; 2],
    side: f64,
    depth: usize,
    gx: &[f64],
    gw: &[f64],
    acc: &mut [f64; MOMENTS],
) {
    // 3 × 3 samples; the square is uncut when they share a sign and stay farther from zero
    // than the field can move between samples (a Lipschitz margin from the gradients).
    let mut min_abs = f64::INFINITY;
    let mut max_grad: f64 = 0.0;
    let mut n_neg = 0;
    for j in 0..3 {
        for i in 0..3 {
            let s = [lo[0] + 0.5 * side * i as f64, lo[1] + 0.5 * side * j as f64];
            let (v, g) = cell.value_and_ref_gradient(s);
            min_abs = min_abs.min(v.abs());
            max_grad = max_grad.max(g[0].hypot(g[1]));
            if v < 0.0 {
                n_neg += 1;
            }
        }
    }
    let uncut = (n_neg == 0 || n_neg == 9) && min_abs > 0.75 * max_grad * side;
    if uncut {
        if n_neg == 9 {
            for (tj, wj) in gx.iter().zip(gw) {
                for (si, wi) in gx.iter().zip(gw) {
                    let s = [
                        lo[0] + 0.5 * side * (si + 1.0),
                        lo[1] + 0.5 * side * (tj + 1.0),
                    ];
                    let (x, det) = cell.map(s);
                    add_moments(acc, wi * wj * 0.25 * side * side * det, x);
                }
            }
        }
        return;
    }
    if depth > 0 {
        let h = 0.5 * side;
        for j in 0..2 {
            for i in 0..2 {
                let sub = [lo[0] + h * i as f64, lo[1] + h * j as f64];
                integrate_square(cell, sub, h, depth - 1, gx, gw, acc);
            }
        }
        return;
    }
    height_function_integral(cell, lo, side, gx, gw, acc);
}

/// The parameters in (a, b) where φ changes sign along the reference line `point(τ)`:
/// sign changes between `SAMPLES` equal sub-intervals, each refined to the root.
fn roots_on_line(
    cell: &CellLevelSet,
    point: impl Fn(f64) -> [f64; 2],
    a: f64,
    b: f64,
    d: usize,
) -> Vec<f64> {
    const SAMPLES: usize = 4;
    let mut roots = Vec::new();
    let mut t_prev = a;
    let mut f_prev = cell.value(point(a));
    for k in 1..=SAMPLES {
        let t = a + (b - a) * k as f64 / SAMPLES as f64;
        let f = cell.value(point(t));
        if (f < 0.0) != (f_prev < 0.0) {
            roots.push(cell.root_on_segment(point(t_prev), point(t), f_prev, f)[d]);
        }
        t_prev = t;
        f_prev = f;
    }
    roots
}

/// The cut sub-square at the finest depth: Gauss lines along the direction `d` in which
/// φ varies most at the centre (the interface is a graph over the other direction `o`
/// there), on each line the intervals with φ < 0 found by root finding and integrated with
/// Gauss points. The outer integral over `o` is split where the interface crosses the
/// sides d = lo and d = hi of the sub-square, since there the length of the negative part
/// has a kink; on each piece it is smooth and the Gauss rule is high-order accurate.
fn height_function_integral(
    cell: &CellLevelSet,
    lo: [f64; 2],
    side: f64,
    gx: &[f64],
    gw: &[f64],
    acc: &mut [f64; MOMENTS],
) {
    let centre = [lo[0] + 0.5 * side, lo[1] + 0.5 * side];
    let (_, g) = cell.value_and_ref_gradient(centre);
    // d: the line direction (along which roots are sought); o: the other one
    let d = if g[1].abs() >= g[0].abs() { 1 } else { 0 };
    let o = 1 - d;
    let at = |so: f64, sd: f64| {
        let mut s = [0.0; 2];
        s[o] = so;
        s[d] = sd;
        s
    };
    let (o0, o1) = (lo[o], lo[o] + side);
    let (d0, d1) = (lo[d], lo[d] + side);
    let mut outer = vec![o0];
    outer.extend(roots_on_line(cell, |so| at(so, d0), o0, o1, o));
    outer.extend(roots_on_line(cell, |so| at(so, d1), o0, o1, o));
    outer.push(o1);
    outer.sort_by(f64::total_cmp);
    for piece in outer.windows(2) {
        let (pa, pb) = (piece[0], piece[1]);
        if pb <= pa {
            continue;
        }
        for (oq, wo) in gx.iter().zip(gw) {
            let so = pa + 0.5 * (pb - pa) * (oq + 1.0);
            let wo = wo * 0.5 * (pb - pa);
            let mut breaks = vec![d0];
            breaks.extend(roots_on_line(cell, |t| at(so, t), d0, d1, d));
            breaks.push(d1);
            for w in breaks.windows(2) {
                let (a, b) = (w[0], w[1]);
                if b <= a || cell.value(at(so, 0.5 * (a + b))) >= 0.0 {
                    continue;
                }
                for (tq, wt) in gx.iter().zip(gw) {
                    let t = a + 0.5 * (b - a) * (tq + 1.0);
                    let (x, det) = cell.map(at(so, t));
                    add_moments(acc, wo * wt * 0.5 * (b - a) * det, x);
                }
            }
        }
    }
}

/// The shape of the solid {φ < 0} of a level set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolidShape {
    /// ∫ H(−φ) by sub-cell integration.
    pub area: f64,
    pub centroid: [f64; 2],
    /// Taylor deformation of the solid's equivalent ellipse (from its second moments; NaN
    /// when the interface is not a closed curve).
    pub taylor_d: f64,
    /// max | |x − centroid| − r0 | over the longest closed interface curve (NaN without one).
    pub radius_deviation: f64,
}

/// The shape of {φ < 0} for the nodal Q2 field `phi`, with the interface polylines it was
/// measured on (`subdivisions` sub-cells per cell edge); `r0` is the reference radius of
/// the radius deviation.
pub fn solid_shape(
    mesh: &QuadMesh,
    dofs: &DofMap,
    phi: &[f64],
    r0: f64,
    subdivisions: usize,
) -> (SolidShape, Vec<Polyline>) {
    let m = solid_moments(mesh, dofs, phi, AreaQuadrature::default());
    let lines = interface_polylines(mesh, dofs, phi, subdivisions);
    // the longest closed curve is the disk's interface
    let curve = lines
        .iter()
        .filter(|l| l.closed)
        .max_by(|a, b| a.length().total_cmp(&b.length()))
        .and_then(|l| shape_measures(l, r0));
    (
        SolidShape {
            area: m.area,
            centroid: m.centroid,
            // from the area integrals (smooth in φ), not the polygon's vertices
            taylor_d: if curve.is_some() {
                m.taylor_d()
            } else {
                f64::NAN
            },
            radius_deviation: curve.map_or(f64::NAN, |c| c.max_radius_deviation),
        },
        lines,
    )
}

/// Shape measures of one closed interface curve, from the polyline as a polygon.
///
/// Taylor deformation: D = (L − B)/(L + B) with L, B the semi-axes of the *equivalent
/// ellipse* of the enclosed region, i.e. L/B = √(λ_max/λ_min) for the eigenvalues of its
/// central second-moment tensor ∫(x − c)(x − c)ᵀ. For an ellipse this is exactly its axis
/// ratio; it uses the whole region and is therefore less noisy than the extreme radii,
/// which are reported too (`radius_min`, `radius_max`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeMeasures {
    /// Enclosed area (positive for a curve around the solid, counter-clockwise).
    pub area: f64,
    pub centroid: [f64; 2],
    pub perimeter: f64,
    /// Taylor deformation (L − B)/(L + B) of the equivalent ellipse.
    pub taylor_d: f64,
    /// Semi-axes L ≥ B of the equivalent ellipse (same area, same second moments' ratio).
    pub semi_axes: [f64; 2],
    /// Inclination of the long axis against the x-axis, in (−π/2, π/2].
    pub angle: f64,
    /// Smallest and largest |x − centroid| over the polyline's points.
    pub radius_min: f64,
    pub radius_max: f64,
    /// max |(|x − centroid|) − r0| over the polyline's points.
    pub max_radius_deviation: f64,
}

/// The shape measures of a closed polyline (`None` for an open one or a degenerate curve);
/// `r0` is the reference radius of the radius deviation (0.5 for cylinder-shear).
pub fn shape_measures(line: &Polyline, r0: f64) -> Option<ShapeMeasures> {
    if !line.closed || line.points.len() < 3 {
        return None;
    }
    // polygon moments by Green's theorem
    let (mut a, mut mx, mut my, mut ixx, mut iyy, mut ixy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (p, q) in line.edges() {
        let cr = p[0] * q[1] - q[0] * p[1];
        a += 0.5 * cr;
        mx += (p[0] + q[0]) * cr / 6.0;
        my += (p[1] + q[1]) * cr / 6.0;
        iyy += (p[0] * p[0] + p[0] * q[0] + q[0] * q[0]) * cr / 12.0; // ∫x²
        ixx += (p[1] * p[1] + p[1] * q[1] + q[1] * q[1]) * cr / 12.0; // ∫y²
        ixy += (p[0] * q[1] + 2.0 * p[0] * p[1] + 2.0 * q[0] * q[1] + q[0] * p[1]) * cr / 24.0;
    }
    if a.abs() < f64::MIN_POSITIVE {
        return None;
    }
    let c = [mx / a, my / a];
    // central moments (dividing by a makes them orientation independent)
    let cxx = iyy / a - c[0] * c[0];
    let cyy = ixx / a - c[1] * c[1];
    let cxy = ixy / a - c[0] * c[1];
    let (l_axis, b_axis, angle) = equivalent_ellipse(a, cxx, cxy, cyy);
    let (mut rmin, mut rmax, mut dev) = (f64::INFINITY, 0.0f64, 0.0f64);
    for p in &line.points {
        let r = (p[0] - c[0]).hypot(p[1] - c[1]);
        rmin = rmin.min(r);
        rmax = rmax.max(r);
        dev = dev.max((r - r0).abs());
    }
    Some(ShapeMeasures {
        area: a,
        centroid: c,
        perimeter: line.length(),
        taylor_d: (l_axis - b_axis) / (l_axis + b_axis),
        semi_axes: [l_axis, b_axis],
        angle,
        radius_min: rmin,
        radius_max: rmax,
        max_radius_deviation: dev,
    })
}

/// The pieces of the interface, counted by kind: what tells an intact set of solids (one
/// outer curve per solid, nothing else) from a broken one (a solid split in two, a bubble of
/// fluid inside it, a piece of {φ < 0} entering from the domain boundary: thesis §4.2.2's
/// "intrusions").
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CurveCounts {
    /// Closed curves with the solid inside (counter-clockwise: the segments have the solid
    /// on their left), one per connected solid.
    pub outer: usize,
    /// Closed curves with fluid inside (clockwise): holes in a solid.
    pub holes: usize,
    /// Chains that end on the domain boundary (or at an unmatched end).
    pub open: usize,
}

/// Counts the interface curves of `lines` ([`interface_polylines`]) by kind; degenerate
/// closed curves (fewer than 3 points or no enclosed area) are not counted.
pub fn count_curves(lines: &[Polyline]) -> CurveCounts {
    let mut c = CurveCounts::default();
    for l in lines {
        if !l.closed {
            c.open += 1;
            continue;
        }
        if l.points.len() < 3 {
            continue;
        }
        // twice the signed area (shoelace): > 0 counter-clockwise
        let twice_area: f64 = l.edges().map(|(p, q)| p[0] * q[1] - q[0] * p[1]).sum();
        if twice_area > 0.0 {
            c.outer += 1;
        } else if twice_area < 0.0 {
            c.holes += 1;
        }
    }
    c
}

/// The smallest and largest |∇φ| on the interface: the physical gradient of the Q2 field at
/// both ends of every zero-level segment (`subdivisions` sub-cells per cell edge), in the
/// segment's own cell. A signed distance has |∇φ| = 1 there; the value leaving a band
/// around 1 is the usual trigger of a reinitialisation (Sussman, Smereka & Osher 1994).
/// `None` when φ has no zero level.
pub fn interface_gradient_range(
    mesh: &QuadMesh,
    dofs: &DofMap,
    phi: &[f64],
    subdivisions: usize,
) -> Option<(f64, f64)> {
    let segments = zero_level_segments(mesh, dofs, phi, subdivisions);
    let mut range: Option<(f64, f64)> = None;
    for s in &segments {
        let cell = CellLevelSet::new(mesh, dofs, phi, s.cell);
        for r in [s.ref_a, s.ref_b] {
            let g = cell.gradient(r);
            let n = g[0].hypot(g[1]);
            range = Some(match range {
                None => (n, n),
                Some((lo, hi)) => (lo.min(n), hi.max(n)),
            });
        }
    }
    range
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::dofmap::FieldSet;
    use std::f64::consts::PI;

    fn nodal(dofs: &DofMap, f: impl Fn([f64; 2]) -> f64) -> Vec<f64> {
        dofs.q2_coords.iter().map(|p| f(*p)).collect()
    }

    fn circle(p: [f64; 2]) -> f64 {
        p[0].hypot(p[1]) - 0.5
    }

    /// The second moments of a rotated ellipse (semi-axes 0.6, 0.3, inclined by 0.4) give
    /// its Taylor deformation (0.6 − 0.3)/(0.6 + 0.3) = 1/3 and its centroid, converging
    /// with the level; the polygon of the extracted interface agrees.
    #[test]
    fn second_moments_give_the_taylor_deformation_of_an_ellipse() {
        let (a, b, angle, centre) = (0.6, 0.3, 0.4f64, [0.05, -0.1]);
        let ellipse = move |p: [f64; 2]| {
            let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
            let (u, v) = (
                dx * angle.cos() + dy * angle.sin(),
                -dx * angle.sin() + dy * angle.cos(),
            );
            (u / a).hypot(v / b) - 1.0
        };
        let exact = (a - b) / (a + b);
        let mut errors = Vec::new();
        for level in 3..=5 {
            let mesh = QuadMesh::square_pm1(level);
            let dofs = DofMap::new(&mesh, &FieldSet::level_set());
            let phi = nodal(&dofs, ellipse);
            let m = solid_moments(&mesh, &dofs, &phi, AreaQuadrature::default());
            errors.push((m.taylor_d() - exact).abs());
            let centroid_error = (m.centroid[0] - centre[0]).hypot(m.centroid[1] - centre[1]);
            assert!(
                centroid_error < 1e-3 / 4f64.powi(level as i32 - 3),
                "{:?}",
                m.centroid
            );
            let lines = interface_polylines(&mesh, &dofs, &phi, 4);
            let polygon = shape_measures(&lines[0], 0.5).unwrap();
            assert!(
                (polygon.taylor_d - m.taylor_d()).abs() < 2e-3,
                "level {level}"
            );
        }
        // measured: 7.6e-5, 1.8e-5, 1.2e-7 at levels 3–5
        assert!(errors[2] < 1e-6, "{errors:?}");
        assert!(errors[2] < errors[1] && errors[1] < errors[0], "{errors:?}");
    }

    #[test]
    fn area_of_the_disk_converges_and_is_below_a_tenth_of_a_percent_at_level_3() {
        let exact = PI * 0.25;
        let mut errors = Vec::new();
        for level in 2..=4 {
            let mesh = QuadMesh::square_pm1(level);
            let dofs = DofMap::new(&mesh, &FieldSet::level_set());
            let phi = nodal(&dofs, circle);
            let m = solid_moments(&mesh, &dofs, &phi, AreaQuadrature::default());
            let err = (m.area - exact).abs() / exact;
            errors.push(err);
            // the measurement itself is converged far below the field's error: a deeper and
            // finer subdivision changes the area by much less than the error
            let fine = solid_moments(
                &mesh,
                &dofs,
                &phi,
                AreaQuadrature {
                    depth: 6,
                    points: 8,
                },
            );
            assert!((fine.area - m.area).abs() < 1e-10 * exact);
            assert!(m.centroid[0].abs() < 1e-12 && m.centroid[1].abs() < 1e-12);
        }
        assert!(errors[1] < 1e-3, "level 3 area error {:.3e}", errors[1]);
        assert!(errors[2] < errors[1] && errors[1] < errors[0], "{errors:?}");
    }

    #[test]
    fn area_of_a_straight_cut_is_exact_on_affine_cells_and_close_on_distorted_ones() {
        // φ = x + 0.3 y − 0.41 is linear, reproduced by Q2 on bilinear cells; the solid part of
        // the unit square is a trapezoid of area 0.41 − 0.15 = 0.26 (for x < 0.41 − 0.3 y).
        // On affine cells the cut is straight in the reference square too, and the height
        // function integral is exact; on the distorted mesh the cut is a hyperbola in the
        // reference square and only the quadrature error remains.
        for (mesh, tol) in [
            (QuadMesh::unit_square(2), 1e-13),
            (QuadMesh::distorted_unit_square(2), 1e-7),
        ] {
            let dofs = DofMap::new(&mesh, &FieldSet::level_set());
            let phi = nodal(&dofs, |p| p[0] + 0.3 * p[1] - 0.41);
            let m = solid_moments(&mesh, &dofs, &phi, AreaQuadrature::default());
            assert!((m.area - 0.26).abs() < tol, "area {}", m.area);
        }
    }

    /// φ = |R(α)ᵀ(x − c)|²_(a,b) − 1: the ellipse with centre c, semi-axes a, b, long axis
    /// at angle α. Not a distance function (|∇φ| runs from 2/a to 2/b along the interface and
    /// grows away from it). A quadratic polynomial composed with a bilinear cell map is
    /// biquadratic, so its Q2 interpolant is exact on every straight-sided cell, affine or
    /// not: the discrete solid is the ellipse itself, of area πab and centroid c.
    fn ellipse(c: [f64; 2], a: f64, b: f64, alpha: f64) -> impl Fn([f64; 2]) -> f64 {
        let (sn, cs) = alpha.sin_cos();
        move |p: [f64; 2]| {
            let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
            let (u, v) = (cs * dx + sn * dy, -sn * dx + cs * dy);
            (u / a).powi(2) + (v / b).powi(2) - 1.0
        }
    }

    /// The much finer sub-cell integration the default is checked against.
    const FINE_AREA: AreaQuadrature = AreaQuadrature {
        depth: 6,
        points: 8,
    };

    /// The bound on the relative error of the default sub-cell integration alone, at levels
    /// 3 and 4 of the meshes below. Measured: at most 1.1e-11 (trapezoids, level 3, the
    /// ellipse; the disk on the non-affine meshes 6.9e-13). One quadtree level less, depth
    /// 1, gives 1.2e-9 … 3.3e-9 for the ellipse and up to 1.1e-8 for the disk at level 3;
    /// one Gauss point less, 4, gives 8.0e-11 … 6.2e-10 for the ellipse: each fails.
    const AREA_INTEGRATION_TOL: f64 = 3e-11;

    /// The three meshes of [0, 1]² at `level`: affine, smoothly distorted, trapezoidal.
    fn unit_square_meshes(level: usize) -> [(&'static str, QuadMesh); 3] {
        [
            ("uniform", QuadMesh::unit_square(level)),
            ("distorted", QuadMesh::distorted_unit_square(level)),
            ("trapezoid", QuadMesh::trapezoidal_unit_square(level)),
        ]
    }

    #[test]
    fn area_of_a_rotated_ellipse_is_exact_on_affine_and_non_affine_cells() {
        let (c, a, b) = ([0.52, 0.47], 0.33, 0.2);
        let exact = PI * a * b;
        for level in 3..=4 {
            for (name, mesh) in unit_square_meshes(level) {
                let dofs = DofMap::new(&mesh, &FieldSet::level_set());
                let phi = nodal(&dofs, ellipse(c, a, b, 0.4));
                let m = solid_moments(&mesh, &dofs, &phi, AreaQuadrature::default());
                let err = (m.area - exact).abs() / exact;
                assert!(
                    err < AREA_INTEGRATION_TOL,
                    "{name} level {level}: ellipse area error {err:.3e}"
                );
                let drift = (m.centroid[0] - c[0]).hypot(m.centroid[1] - c[1]);
                // measured at most 2.6e-12
                assert!(
                    drift < 1e-11,
                    "{name} level {level}: centroid off by {drift:.3e}"
                );
            }
        }
    }

    #[test]
    fn area_of_a_disk_on_non_affine_meshes_is_converged_in_the_sub_cell_integration() {
        // a distance function whose Q2 interpolant is not exact: the reference is the much
        // finer integration of the same field, and the field's own error must converge
        let (c, r) = ([0.52, 0.47], 0.3);
        let exact = PI * r * r;
        let disk = |p: [f64; 2]| (p[0] - c[0]).hypot(p[1] - c[1]) - r;
        let mut field_errors = [Vec::new(), Vec::new()];
        for level in 3..=4 {
            // the distorted and the trapezoidal mesh
            for (k, (name, mesh)) in unit_square_meshes(level).into_iter().skip(1).enumerate() {
                let dofs = DofMap::new(&mesh, &FieldSet::level_set());
                let phi = nodal(&dofs, disk);
                let m = solid_moments(&mesh, &dofs, &phi, AreaQuadrature::default());
                let fine = solid_moments(&mesh, &dofs, &phi, FINE_AREA);
                let err = (m.area - fine.area).abs() / exact;
                assert!(
                    err < AREA_INTEGRATION_TOL,
                    "{name} level {level}: default against fine {err:.3e}"
                );
                field_errors[k].push((fine.area - exact).abs() / exact);
            }
        }
        for e in field_errors {
            assert!(e[0] < 2e-4 && e[1] < e[0] / 4.0, "field area errors {e:?}");
        }
    }

    #[test]
    fn circle_polyline_is_closed_with_the_right_length() {
        let mesh = QuadMesh::square_pm1(4);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let phi = nodal(&dofs, circle);
        let lines = interface_polylines(&mesh, &dofs, &phi, 4);
        assert_eq!(lines.len(), 1, "one closed curve");
        assert!(lines[0].closed);
        let len = lines[0].length();
        assert!((len - PI).abs() / PI < 1e-3, "length {len}");
        // every vertex is a root of the discrete field, and lies on the circle to the Q2
        // interpolation error
        for p in &lines[0].points {
            let v = crate::fem::probe::evaluate(&mesh, &dofs, &phi, "phi", *p).unwrap();
            assert!(v.abs() < 1e-12, "φ_h = {v} at a polyline vertex");
            assert!(
                circle(*p).abs() < 5e-4,
                "vertex off the circle by {}",
                circle(*p)
            );
        }
        let s = shape_measures(&lines[0], 0.5).unwrap();
        assert!(s.area > 0.0, "counter-clockwise around the solid");
        assert!(s.max_radius_deviation < 5e-4 && s.taylor_d < 1e-4);
    }

    #[test]
    fn two_disks_give_two_curves() {
        let mesh = QuadMesh::square_pm1(4);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let phi = nodal(&dofs, |p| {
            let a = (p[0] + 0.5).hypot(p[1]) - 0.3;
            let b = (p[0] - 0.5).hypot(p[1] - 0.2) - 0.25;
            a.min(b)
        });
        let lines = interface_polylines(&mesh, &dofs, &phi, 4);
        assert_eq!(lines.len(), 2);
        let mut r: Vec<f64> = lines
            .iter()
            .map(|l| (shape_measures(l, 0.0).unwrap().area / PI).sqrt())
            .collect();
        r.sort_by(f64::total_cmp);
        assert!(
            (r[0] - 0.25).abs() < 1e-3 && (r[1] - 0.3).abs() < 1e-3,
            "{r:?}"
        );
    }

    #[test]
    fn taylor_deformation_of_an_ellipse() {
        // semi-axes 0.6 and 0.4, tilted by 0.3 rad: D = 0.2 / 1.0
        let (a, b, alpha) = (0.6f64, 0.4f64, 0.3f64);
        let mesh = QuadMesh::square_pm1(5);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let phi = nodal(&dofs, |p| {
            let (c, s) = (alpha.cos(), alpha.sin());
            let (x, y) = (c * p[0] + s * p[1], -s * p[0] + c * p[1]);
            ((x / a).powi(2) + (y / b).powi(2)).sqrt() - 1.0
        });
        let lines = interface_polylines(&mesh, &dofs, &phi, 4);
        assert_eq!(lines.len(), 1);
        let s = shape_measures(&lines[0], 0.5).unwrap();
        assert!((s.taylor_d - 0.2).abs() < 1e-3, "D = {}", s.taylor_d);
        assert!((s.semi_axes[0] - a).abs() < 1e-3 && (s.semi_axes[1] - b).abs() < 1e-3);
        assert!((s.angle - alpha).abs() < 1e-3, "angle {}", s.angle);
        assert!((s.radius_max - a).abs() < 2e-3 && (s.radius_min - b).abs() < 2e-3);
        assert!((s.max_radius_deviation - 0.1).abs() < 2e-3);
    }

    #[test]
    fn an_open_curve_ends_on_the_boundary() {
        let mesh = QuadMesh::square_pm1(3);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let phi = nodal(&dofs, |p| p[1] - 0.1 * p[0] - 0.13);
        let lines = interface_polylines(&mesh, &dofs, &phi, 2);
        assert_eq!(lines.len(), 1);
        assert!(!lines[0].closed);
        let exact = 2.0 * (1.0f64 + 0.01).sqrt();
        assert!((lines[0].length() - exact).abs() < 1e-10);
        assert!(shape_measures(&lines[0], 0.5).is_none());
    }

    #[test]
    fn curve_counts_tell_solids_holes_and_boundary_pieces_apart() {
        let mesh = QuadMesh::square_pm1(4);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let count = |f: &dyn Fn([f64; 2]) -> f64| {
            count_curves(&interface_polylines(&mesh, &dofs, &nodal(&dofs, f), 4))
        };
        let one = CurveCounts {
            outer: 1,
            holes: 0,
            open: 0,
        };
        assert_eq!(count(&circle), one);
        // two disks
        let two = count(&|p| ((p[0] + 0.5).hypot(p[1]) - 0.3).min((p[0] - 0.5).hypot(p[1]) - 0.25));
        assert_eq!(two, CurveCounts { outer: 2, ..one });
        // a ring 0.3 < r < 0.6: one solid with a hole
        let ring = count(&|p| (p[0].hypot(p[1]) - 0.45).abs() - 0.15);
        assert_eq!(ring, CurveCounts { holes: 1, ..one });
        // the disk and a strip entering from the left side (x < −0.8)
        let intrusion = count(&|p| circle(p).min(p[0] + 0.8));
        assert_eq!(intrusion, CurveCounts { open: 1, ..one });
        assert_eq!(count(&|_| 1.0), CurveCounts::default());
    }

    #[test]
    fn interface_gradient_of_a_distance_is_one_and_scales() {
        let mesh = QuadMesh::square_pm1(4);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let (lo, hi) = interface_gradient_range(&mesh, &dofs, &nodal(&dofs, circle), 4).unwrap();
        // the Q2 interpolant's gradient error, O(h²): 3.5e-3 at h = 1/8
        assert!(
            (lo - 1.0).abs() < 1e-2 && (hi - 1.0).abs() < 1e-2,
            "{lo} {hi}"
        );
        // φ = 3·(r − 0.5) + 0.4·(r − 0.5)²: |∇φ| = 3 on r = 0.5
        let stretched = |p: [f64; 2]| 3.0 * circle(p) + 0.4 * circle(p).powi(2);
        let (lo, hi) = interface_gradient_range(&mesh, &dofs, &nodal(&dofs, stretched), 4).unwrap();
        assert!(
            (lo - 3.0).abs() < 3e-2 && (hi - 3.0).abs() < 3e-2,
            "{lo} {hi}"
        );
        assert!(interface_gradient_range(&mesh, &dofs, &nodal(&dofs, |_| 1.0), 4).is_none());
    }
}
