//! The redistancing family of thesis §3.3 beyond its brute force, and when to apply it.
//!
//! * [`nearest_segment_distance_fast`]: brute-force redistancing (thesis §3.3.1) with the
//!   nearest zero-level segment found in an R*-tree over the segments (`rstar`, Beckmann et
//!   al. 1990) instead of a scan: O(N log M) for N nodes and M segments, the same distances
//!   as the scan (the same segment, the same foot point on the Q2 zero set) up to ties.
//! * [`fast_marching`]: the interface band (the nodes of the cut cells) set to the exact
//!   distance as above, the rest of the Q2 nodes by fast marching (Sethian 1996; on a
//!   triangulation of the Q2 node lattice as Kimmel & Sethian 1998): O(N log N), first order
//!   away from the band.
//! * [`correct_area`]: the optional global area correction, φ ← φ + c with the one constant c
//!   for which the area of {φ < 0} (all solids together) equals a reference area; a shift
//!   moves every interface along its normal by c/|∇φ|, so for several solids it restores
//!   their *total* area, not each one's.
//! * [`Reinitialiser`]: a method with its schedule ([`Trigger`]: every k sub-steps, or when
//!   |∇φ| on the interface leaves a band [a, b]) and its cost (calls, seconds).
//!
//! Sign convention as [`crate::solid::level_set`]: φ < 0 in the solid.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::time::Instant;

use rstar::primitives::{GeomWithData, Line};
use rstar::RTree;

use crate::fem::dofmap::DofMap;
use crate::fem::element::Q2_NODES;
use crate::fem::mesh::QuadMesh;
use crate::solid::interface::{
    interface_gradient_range, solid_moments, zero_level_segments, AreaQuadrature, CellLevelSet,
    Segment,
};
use crate::solid::level_set::{
    phi_nodal, phi_nodal_mut, reinitialise, LevelSetError, ReinitReport, Reinitialisation,
};

/// The distance from `p` to the discrete interface near segment `s`: to the foot point on
/// the Q2 zero set of the segment's cell, found from the chord's closest point (so the chord
/// error does not shrink the solid); the chord distance `chord` when the projection fails.
pub(crate) fn foot_distance(
    cells: &HashMap<usize, CellLevelSet>,
    s: &Segment,
    p: [f64; 2],
    chord: f64,
) -> f64 {
    let (_, t) = s.closest(p);
    let s0 = [
        s.ref_a[0] + t * (s.ref_b[0] - s.ref_a[0]),
        s.ref_a[1] + t * (s.ref_b[1] - s.ref_a[1]),
    ];
    match cells[&s.cell].foot_point(p, s0) {
        Some(f) => (p[0] - f[0]).hypot(p[1] - f[1]),
        None => chord,
    }
}

/// The restrictions of φ to the cells that hold segments.
pub(crate) fn cut_cells(
    mesh: &QuadMesh,
    dofs: &DofMap,
    phi: &[f64],
    segments: &[Segment],
) -> HashMap<usize, CellLevelSet> {
    segments
        .iter()
        .map(|s| (s.cell, CellLevelSet::new(mesh, dofs, phi, s.cell)))
        .collect()
}

type IndexedLine = GeomWithData<Line<[f64; 2]>, usize>;

/// An R*-tree over the zero-level segments (bulk loaded, O(M log M)).
pub struct SegmentIndex<'s> {
    segments: &'s [Segment],
    tree: RTree<IndexedLine>,
}

impl<'s> SegmentIndex<'s> {
    pub fn new(segments: &'s [Segment]) -> Self {
        let lines = segments
            .iter()
            .enumerate()
            .map(|(k, s)| GeomWithData::new(Line::new(s.a, s.b), k))
            .collect();
        Self {
            segments,
            tree: RTree::bulk_load(lines),
        }
    }

    /// The nearest segment to `p` and the chord distance to it (None without segments). The
    /// tree orders by its own squared distance; the candidates within a relative 1e-12 of
    /// the nearest are compared by [`Segment::distance`], as the scan does, so that a tie
    /// (a node nearest to a vertex shared by two segments) is decided by the same measure.
    pub fn nearest(&self, p: [f64; 2]) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        let mut limit = f64::INFINITY;
        for (item, d2) in self.tree.nearest_neighbor_iter_with_distance_2(p) {
            if d2 > limit {
                break;
            }
            let k = item.data;
            let d = self.segments[k].distance(p);
            if best.is_none_or(|(bk, bd)| d < bd || (d == bd && k < bk)) {
                best = Some((k, d));
            }
            if limit.is_infinite() {
                limit = d2 * (1.0 + 1e-12) + 1e-300;
            }
        }
        best
    }
}

/// Brute-force redistancing (thesis §3.3.1, as [`Reinitialisation::BruteForce`]) with the
/// nearest segment from a [`SegmentIndex`]: every node reset to its distance to the discrete
/// interface, its sign kept.
pub fn nearest_segment_distance_fast(
    mesh: &QuadMesh,
    dofs: &DofMap,
    phi: &mut [f64],
    subdivisions: usize,
) -> ReinitReport {
    let segments = zero_level_segments(mesh, dofs, phi, subdivisions);
    let mut report = ReinitReport {
        segments: segments.len(),
        ..Default::default()
    };
    if segments.is_empty() {
        return report;
    }
    let cells = cut_cells(mesh, dofs, phi, &segments);
    let index = SegmentIndex::new(&segments);
    for (v, p) in phi.iter_mut().zip(&dofs.q2_coords) {
        let (k, chord) = index.nearest(*p).expect("segments exist");
        let d = foot_distance(&cells, &segments[k], *p, chord);
        let new = if *v < 0.0 { -d } else { d };
        if new != *v {
            report.changed += 1;
        }
        *v = new;
    }
    report
}

/// A heap entry of fast marching: the tentative distance of a node (smallest first).
#[derive(PartialEq)]
struct Tentative(f64, usize);

impl Eq for Tentative {}

impl PartialOrd for Tentative {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Tentative {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

/// The triangles of the Q2 node lattice: each cell's 3 × 3 nodes make 4 sub-squares, each
/// cut along both diagonals (4 triangles: the update then has no preferred diagonal). The
/// corners carry their positions in the cell (so a triangle across a periodic seam has its
/// true shape, not the identified nodes' stored coordinates).
struct LatticeTriangles {
    /// Per node: the triangles (node ids, positions) it belongs to.
    of_node: Vec<Vec<u32>>,
    nodes: Vec<[usize; 3]>,
    points: Vec<[[f64; 2]; 3]>,
}

impl LatticeTriangles {
    fn new(mesh: &QuadMesh, dofs: &DofMap) -> Self {
        // local node of lattice position (i, j) ∈ {0, 1, 2}²
        let mut local = [[0usize; 3]; 3];
        for (a, s) in Q2_NODES.iter().enumerate() {
            local[(s[0] + 1.0) as usize][(s[1] + 1.0) as usize] = a;
        }
        let mut out = Self {
            of_node: vec![Vec::new(); dofs.n_q2_nodes],
            nodes: Vec::with_capacity(16 * mesh.n_cells()),
            points: Vec::with_capacity(16 * mesh.n_cells()),
        };
        for c in 0..mesh.n_cells() {
            let geo = mesh.cell_geometry(c);
            let ids = &dofs.cell_q2_nodes[c];
            for i in 0..2 {
                for j in 0..2 {
                    let q = [
                        local[i][j],
                        local[i + 1][j],
                        local[i + 1][j + 1],
                        local[i][j + 1],
                    ];
                    for tri in [[0, 1, 2], [0, 2, 3], [0, 1, 3], [1, 2, 3]] {
                        let t = out.nodes.len() as u32;
                        let n = tri.map(|k| ids[q[k]]);
                        out.nodes.push(n);
                        out.points.push(tri.map(|k| geo[q[k]]));
                        for &node in &n {
                            out.of_node[node].push(t);
                        }
                    }
                }
            }
        }
        out
    }
}

/// The fast-marching update of the corner `c` of a triangle from its two accepted corners
/// a and b with distances ta, tb: the smallest arrival time of a planar front, min over
/// λ ∈ [0, 1] of λ ta + (1 − λ) tb + |c − (λ a + (1 − λ) b)|, which is convex in λ, so its
/// minimiser is the stationary point (root of a quadratic) or an end (the edge updates).
fn triangle_update(c: [f64; 2], a: [f64; 2], b: [f64; 2], ta: f64, tb: f64) -> f64 {
    let pa = [a[0] - c[0], a[1] - c[1]];
    let pb = [b[0] - c[0], b[1] - c[1]];
    let e = [pa[0] - pb[0], pa[1] - pb[1]];
    let f = |l: f64| {
        let p = [pb[0] + l * e[0], pb[1] + l * e[1]];
        tb + l * (ta - tb) + p[0].hypot(p[1])
    };
    let mut best = f(0.0).min(f(1.0));
    let (ee, be, bb) = (
        e[0] * e[0] + e[1] * e[1],
        pb[0] * e[0] + pb[1] * e[1],
        pb[0] * pb[0] + pb[1] * pb[1],
    );
    let d2 = (ta - tb) * (ta - tb);
    // f'(λ) = 0  ⇔  (be + λ ee)² = δ² (bb + 2λ be + λ² ee), δ = ta − tb
    let qa = ee * (ee - d2);
    let qb = 2.0 * be * (ee - d2);
    let qc = be * be - d2 * bb;
    if qa.abs() > 1e-300 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let s = disc.sqrt();
            for l in [(-qb + s) / (2.0 * qa), (-qb - s) / (2.0 * qa)] {
                if (0.0..=1.0).contains(&l) {
                    best = best.min(f(l));
                }
            }
        }
    }
    best
}

/// Fast-marching redistancing on the Q2 nodes: the nodes of the cut cells get their
/// distance to the discrete interface (as the fast brute force), the others the arrival
/// time of a front from them, marched in order of distance on `LatticeTriangles`; every
/// node keeps its sign. First order away from the band (planar-front updates).
pub fn fast_marching(
    mesh: &QuadMesh,
    dofs: &DofMap,
    phi: &mut [f64],
    subdivisions: usize,
) -> ReinitReport {
    let segments = zero_level_segments(mesh, dofs, phi, subdivisions);
    let mut report = ReinitReport {
        segments: segments.len(),
        ..Default::default()
    };
    if segments.is_empty() {
        return report;
    }
    let cells = cut_cells(mesh, dofs, phi, &segments);
    let index = SegmentIndex::new(&segments);
    let n = phi.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut accepted = vec![false; n];
    let mut heap = BinaryHeap::new();
    for &c in cells.keys() {
        for &node in &dofs.cell_q2_nodes[c] {
            if dist[node].is_finite() {
                continue;
            }
            let p = dofs.q2_coords[node];
            let (k, chord) = index.nearest(p).expect("segments exist");
            dist[node] = foot_distance(&cells, &segments[k], p, chord);
            heap.push(Tentative(dist[node], node));
        }
    }
    let tris = LatticeTriangles::new(mesh, dofs);
    let band: Vec<bool> = dist.iter().map(|d| d.is_finite()).collect();
    while let Some(Tentative(d, node)) = heap.pop() {
        if accepted[node] || d > dist[node] {
            continue;
        }
        accepted[node] = true;
        for &t in &tris.of_node[node] {
            let (ids, pts) = (tris.nodes[t as usize], tris.points[t as usize]);
            for c in 0..3 {
                let target = ids[c];
                if accepted[target] || band[target] {
                    continue;
                }
                let (i, j) = ((c + 1) % 3, (c + 2) % 3);
                let mut trial = f64::INFINITY;
                match (accepted[ids[i]], accepted[ids[j]]) {
                    (true, true) => {
                        trial = triangle_update(pts[c], pts[i], pts[j], dist[ids[i]], dist[ids[j]])
                    }
                    (true, false) | (false, true) => {
                        let k = if accepted[ids[i]] { i } else { j };
                        trial = dist[ids[k]] + (pts[c][0] - pts[k][0]).hypot(pts[c][1] - pts[k][1]);
                    }
                    _ => {}
                }
                if trial < dist[target] {
                    dist[target] = trial;
                    heap.push(Tentative(trial, target));
                }
            }
        }
    }
    for (v, d) in phi.iter_mut().zip(&dist) {
        if !d.is_finite() {
            continue;
        }
        let new = if *v < 0.0 { -d } else { *d };
        if new != *v {
            report.changed += 1;
        }
        *v = new;
    }
    report
}

/// What the area correction did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AreaCorrectionReport {
    /// The constant added to φ.
    pub shift: f64,
    pub area_before: f64,
    pub area_after: f64,
    pub iterations: usize,
}

/// Shifts φ by the constant c for which the area of {φ < 0} equals `target` (global: every
/// solid together): secant iterations on A(c) − target, started with the Newton step
/// dA/dc = −L (L the interface length, exact for |∇φ| = 1), to |A − target| ≤ 1e-13·target
/// or 30 iterations.
pub fn correct_area(
    mesh: &QuadMesh,
    dofs: &DofMap,
    phi: &mut [f64],
    target: f64,
    quadrature: AreaQuadrature,
    subdivisions: usize,
) -> Result<AreaCorrectionReport, LevelSetError> {
    if !(target > 0.0 && target.is_finite()) {
        return Err(LevelSetError::Parameter(format!(
            "area correction needs a positive target area, got {target}"
        )));
    }
    let base = phi.to_vec();
    let area = |c: f64, phi: &mut [f64]| {
        for (v, b) in phi.iter_mut().zip(&base) {
            *v = b + c;
        }
        solid_moments(mesh, dofs, phi, quadrature).area
    };
    let a0 = solid_moments(mesh, dofs, phi, quadrature).area;
    let mut report = AreaCorrectionReport {
        area_before: a0,
        area_after: a0,
        ..Default::default()
    };
    let length: f64 = zero_level_segments(mesh, dofs, &base, subdivisions)
        .iter()
        .map(Segment::length)
        .sum();
    if length <= 0.0 || (a0 - target).abs() <= 1e-13 * target {
        return Ok(report);
    }
    let (mut c0, mut f0) = (0.0, a0 - target);
    let mut c1 = f0 / length;
    let mut f1 = area(c1, phi) - target;
    let mut iterations = 1;
    while f1.abs() > 1e-13 * target && iterations < 30 && f1 != f0 {
        let c2 = c1 - f1 * (c1 - c0) / (f1 - f0);
        (c0, f0) = (c1, f1);
        c1 = c2;
        f1 = area(c1, phi) - target;
        iterations += 1;
    }
    // phi holds base + c1
    report.shift = c1;
    report.area_after = f1 + target;
    report.iterations = iterations;
    Ok(report)
}

/// When the post-step reinitialisation is applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// Every k-th sub-step of the time scheme (k = 1: after every one).
    Every { k: usize },
    /// When |∇φ| on the interface ([`interface_gradient_range`]) leaves [lo, hi], checked after every
    /// sub-step.
    GradientBand { lo: f64, hi: f64 },
}

impl Default for Trigger {
    fn default() -> Self {
        Trigger::Every { k: 1 }
    }
}

/// The optional area correction after a reinitialisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AreaCorrection {
    #[default]
    None,
    /// [`correct_area`] to the area of the first φ the reinitialiser saw (all solids).
    Global,
}

/// When to reinitialise and whether to correct the area (with a method, see
/// [`Reinitialiser`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReinitSchedule {
    pub trigger: Trigger,
    pub area_correction: AreaCorrection,
}

impl ReinitSchedule {
    pub fn validate(&self) -> Result<(), LevelSetError> {
        match self.trigger {
            Trigger::Every { k: 0 } => Err(LevelSetError::Parameter(
                "a reinitialisation every k steps needs k ≥ 1".into(),
            )),
            Trigger::GradientBand { lo, hi } if !(lo > 0.0 && lo < 1.0 && hi > 1.0) => {
                Err(LevelSetError::Parameter(format!(
                    "the |∇φ| band [a, b] needs 0 < a < 1 < b, got [{lo}, {hi}]"
                )))
            }
            _ => Ok(()),
        }
    }
}

/// The cost of the post-step reinitialisations of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReinitStats {
    /// Reinitialisations applied (the trigger fired).
    pub calls: usize,
    /// Seconds spent in them (with the area corrections) and in the trigger checks.
    pub seconds: f64,
}

impl ReinitStats {
    /// Seconds per call (NaN before the first).
    pub fn seconds_per_call(&self) -> f64 {
        if self.calls == 0 {
            f64::NAN
        } else {
            self.seconds / self.calls as f64
        }
    }
}

/// A reinitialisation method with its schedule and its counters: called after every
/// sub-step with the φ before it, it applies the method when the trigger fires, then the
/// area correction.
#[derive(Debug, Clone, PartialEq)]
pub struct Reinitialiser {
    pub method: Reinitialisation,
    pub schedule: ReinitSchedule,
    pub stats: ReinitStats,
    substeps: usize,
    /// The area of the first φ seen (the area correction's target).
    reference_area: Option<f64>,
}

/// Sub-grid of the interface for the trigger's |∇φ| and the area correction's length.
const TRIGGER_SUBDIVISIONS: usize = 4;

impl Reinitialiser {
    pub fn new(method: Reinitialisation, schedule: ReinitSchedule) -> Self {
        Self {
            method,
            schedule,
            stats: ReinitStats::default(),
            substeps: 0,
            reference_area: None,
        }
    }

    /// Whether anything is done after a step (a post-step method or an area correction).
    pub fn is_active(&self) -> bool {
        !matches!(
            self.method,
            Reinitialisation::None | Reinitialisation::Implicit { .. }
        ) || self.schedule.area_correction != AreaCorrection::None
    }

    /// Whether the next call takes the reference area from its `old` vector.
    pub fn needs_reference_area(&self) -> bool {
        self.reference_area.is_none() && self.schedule.area_correction != AreaCorrection::None
    }

    /// The area target of the correction (None until the first call).
    pub fn reference_area(&self) -> Option<f64> {
        self.reference_area
    }

    /// After a sub-step: φ in `x` (a vector of `dofs`), `old` the vector before the
    /// sub-step (its φ gives the reference area at the first call). Returns what the method
    /// did (default when the trigger did not fire).
    pub fn after_substep(
        &mut self,
        mesh: &QuadMesh,
        dofs: &DofMap,
        x: &mut [f64],
        old: &[f64],
    ) -> Result<ReinitReport, LevelSetError> {
        self.schedule.validate()?;
        if !self.is_active() {
            return Ok(ReinitReport::default());
        }
        let started = Instant::now();
        let quad = AreaQuadrature::default();
        if self.needs_reference_area() {
            self.reference_area = Some(solid_moments(mesh, dofs, phi_nodal(dofs, old)?, quad).area);
        }
        self.substeps += 1;
        let fire = match self.schedule.trigger {
            Trigger::Every { k } => self.substeps.is_multiple_of(k),
            Trigger::GradientBand { lo, hi } => {
                interface_gradient_range(mesh, dofs, phi_nodal(dofs, x)?, TRIGGER_SUBDIVISIONS)
                    .is_some_and(|(gmin, gmax)| gmin < lo || gmax > hi)
            }
        };
        let mut report = ReinitReport::default();
        if fire {
            report = reinitialise(mesh, dofs, x, self.method)?;
            if let (AreaCorrection::Global, Some(target)) =
                (self.schedule.area_correction, self.reference_area)
            {
                correct_area(
                    mesh,
                    dofs,
                    phi_nodal_mut(dofs, x)?,
                    target,
                    quad,
                    TRIGGER_SUBDIVISIONS,
                )?;
            }
            report.fired = true;
            self.stats.calls += 1;
        }
        self.stats.seconds += started.elapsed().as_secs_f64();
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::dofmap::{DofMap, FieldSet};
    use crate::solid::level_set::{initialise, Disk};

    fn distorted(dofs: &DofMap, x: &mut [f64], disks: &[Disk]) {
        // a level set with the right zero set but far from a distance: (d·(1 + d²)) · 2,
        // tilted by a smooth factor
        initialise(dofs, x, disks).unwrap();
        for (v, p) in x.iter_mut().zip(&dofs.q2_coords) {
            *v = *v * (1.0 + *v * *v) * (2.0 + 0.5 * (3.0 * p[0]).sin());
        }
    }

    fn two_disks() -> Vec<Disk> {
        vec![
            Disk {
                centre: [-0.4, 0.2],
                radius: 0.3,
            },
            Disk {
                centre: [0.45, -0.25],
                radius: 0.25,
            },
        ]
    }

    /// The R*-tree search finds the same nearest segment (or an equally near one), so the
    /// fast brute force gives the scan's values to round-off, on one disk and on two.
    #[test]
    fn fast_brute_force_equals_brute_force() {
        let one = vec![Disk {
            centre: [0.1, -0.05],
            radius: 0.5,
        }];
        for (level, disks) in [(3, one.clone()), (4, one), (4, two_disks())] {
            let mesh = QuadMesh::square_pm1(level);
            let dofs = DofMap::new(&mesh, &FieldSet::level_set());
            let mut x = vec![0.0; dofs.n_dofs];
            distorted(&dofs, &mut x, &disks);
            let mut slow = x.clone();
            let rs = reinitialise(
                &mesh,
                &dofs,
                &mut slow,
                Reinitialisation::BruteForce { subdivisions: 8 },
            )
            .unwrap();
            let rf = reinitialise(
                &mesh,
                &dofs,
                &mut x,
                Reinitialisation::FastBruteForce { subdivisions: 8 },
            )
            .unwrap();
            assert_eq!(rs.segments, rf.segments);
            assert!(rf.changed > dofs.n_dofs / 2);
            let worst = x
                .iter()
                .zip(&slow)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                worst < 1e-12,
                "level {level}: fast and scan differ by {worst}"
            );
        }
    }

    /// Fast marching from a distorted field of a disk r = 0.5 on [−1, 1]², against the exact
    /// |x − c| − r at the nodes, levels 3–6. Outside the disk (expanding fronts) the error is
    /// first order: a fitted rate ≥ 0.9 (measured 8.5e-3 → 1.2e-3, rate 0.93, ratios → 2).
    /// Inside, the fronts converge on the centre (where the characteristics meet) and the
    /// error there falls only like h^0.57 (measured 4.2e-2 → 1.3e-2), so over all nodes the
    /// stated bound is the error < 0.5 h on each level (measured 0.17 h … 0.40 h).
    #[test]
    fn fast_marching_is_a_distance_within_order_h() {
        let disk = Disk {
            centre: [0.1, -0.05],
            radius: 0.5,
        };
        let mut outside = Vec::new();
        let mut hs = Vec::new();
        for level in 3..=6 {
            let mesh = QuadMesh::square_pm1(level);
            let dofs = DofMap::new(&mesh, &FieldSet::level_set());
            let mut x = vec![0.0; dofs.n_dofs];
            distorted(&dofs, &mut x, &[disk]);
            let rep = fast_marching(&mesh, &dofs, &mut x, 8);
            assert!(rep.segments > 0);
            let (mut all, mut out) = (0.0f64, 0.0f64);
            for (v, p) in x.iter().zip(&dofs.q2_coords) {
                let r = (p[0] - disk.centre[0]).hypot(p[1] - disk.centre[1]);
                let e = (v - (r - disk.radius)).abs();
                all = all.max(e);
                if r >= disk.radius {
                    out = out.max(e);
                }
            }
            let h = 2.0 / (1 << level) as f64;
            assert!(
                all < 0.5 * h,
                "level {level}: error {all} ≥ h/2 = {}",
                h / 2.0
            );
            outside.push(out);
            hs.push(h);
        }
        // least-squares slope of log error against log h
        let lx: Vec<f64> = hs.iter().map(|h| h.ln()).collect();
        let ly: Vec<f64> = outside.iter().map(|e| e.ln()).collect();
        let n = lx.len() as f64;
        let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
        let rate = lx
            .iter()
            .zip(&ly)
            .map(|(x, y)| (x - mx) * (y - my))
            .sum::<f64>()
            / lx.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>();
        assert!(
            rate > 0.9,
            "fast-marching rate outside {rate:.2}, errors {outside:?}"
        );
    }

    /// The global correction brings the total area back to the target to 1e-10 (relative)
    /// after a shrinking perturbation of two disks.
    #[test]
    fn area_correction_restores_the_area() {
        let mesh = QuadMesh::square_pm1(4);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let mut x = vec![0.0; dofs.n_dofs];
        initialise(&dofs, &mut x, &two_disks()).unwrap();
        let quad = AreaQuadrature::default();
        let target = solid_moments(&mesh, &dofs, &x, quad).area;
        for v in x.iter_mut() {
            *v += 0.013;
        }
        let before = solid_moments(&mesh, &dofs, &x, quad).area;
        assert!((before - target).abs() / target > 1e-2);
        let rep = correct_area(&mesh, &dofs, &mut x, target, quad, 4).unwrap();
        let after = solid_moments(&mesh, &dofs, &x, quad).area;
        assert!(
            (after - target).abs() / target < 1e-10,
            "area {target} → {before} → {after} ({} iterations)",
            rep.iterations
        );
        assert!((rep.shift + 0.013).abs() < 1e-3, "shift {}", rep.shift);
    }

    /// Every k: fires at sub-steps k, 2k, …; the gradient band fires only when |∇φ| at the
    /// interface leaves [a, b] (φ scaled by 1.5 leaves [0.8, 1.2], a distance does not).
    #[test]
    fn the_trigger_fires_as_specified() {
        let mesh = QuadMesh::square_pm1(3);
        let dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let disks = [Disk {
            centre: [0.0, 0.1],
            radius: 0.45,
        }];
        let mut x = vec![0.0; dofs.n_dofs];
        initialise(&dofs, &mut x, &disks).unwrap();
        let old = x.clone();
        let method = Reinitialisation::FastBruteForce { subdivisions: 4 };
        let mut every3 = Reinitialiser::new(
            method,
            ReinitSchedule {
                trigger: Trigger::Every { k: 3 },
                ..Default::default()
            },
        );
        let fired: Vec<bool> = (0..7)
            .map(|_| {
                every3
                    .after_substep(&mesh, &dofs, &mut x, &old)
                    .unwrap()
                    .fired
            })
            .collect();
        assert_eq!(fired, [false, false, true, false, false, true, false]);
        assert_eq!(every3.stats.calls, 2);
        let mut band = Reinitialiser::new(
            method,
            ReinitSchedule {
                trigger: Trigger::GradientBand { lo: 0.8, hi: 1.2 },
                ..Default::default()
            },
        );
        let mut y = old.clone();
        assert!(
            !band
                .after_substep(&mesh, &dofs, &mut y, &old)
                .unwrap()
                .fired
        );
        for v in y.iter_mut() {
            *v *= 1.5;
        }
        let (gmin, gmax) = interface_gradient_range(&mesh, &dofs, &y, 4).unwrap();
        assert!(gmin > 1.4 && gmax < 1.6, "{gmin} {gmax}");
        assert!(
            band.after_substep(&mesh, &dofs, &mut y, &old)
                .unwrap()
                .fired
        );
        // redistanced: back inside the band
        let (gmin, gmax) = interface_gradient_range(&mesh, &dofs, &y, 4).unwrap();
        assert!(gmin > 0.95 && gmax < 1.05, "{gmin} {gmax}");
        assert!(
            !band
                .after_substep(&mesh, &dofs, &mut y, &old)
                .unwrap()
                .fired
        );
        assert_eq!(band.stats.calls, 1);
        assert!(band.stats.seconds > 0.0);
        // a bad band is refused
        let mut bad = Reinitialiser::new(
            method,
            ReinitSchedule {
                trigger: Trigger::GradientBand { lo: 1.1, hi: 1.2 },
                ..Default::default()
            },
        );
        assert!(bad.after_substep(&mesh, &dofs, &mut y, &old).is_err());
    }
}
