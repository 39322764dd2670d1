//! The level set φ that marks the solid on the fixed mesh (thesis ch. 3, SPEC §3):
//! initialisation as a signed distance, transport by the θ-scheme with Q2 Galerkin (thesis
//! eq. (3.2.1)) or a stabilised variant, and the three reinitialisations of thesis §3.3.
//!
//! **Sign convention** (the thesis', kept throughout the project): φ < 0 inside the solid,
//! φ = |x − c| − r at t = 0, so solid = {φ < 0} and its area is ∫ H(−φ)
//! ([`crate::solid::interface::solid_moments`]).
//!
//! φ is a Q2 field named `"phi"` in a [`DofMap`]; it may be one field among u₁, u₂, p, B, φ,
//! so it is always addressed through its field offset ([`phi_nodal`]), never assumed to
//! be field 0. The velocity that transports it is given as Q2 nodal values on the same
//! nodes (`DofMap::q2_coords`), or, when the transport is composed into a monolithic
//! system, read from the u₁, u₂ unknowns of the same cell ([`Velocity::Unknowns`]).
//!
//! Transport (thesis eq. (3.2.1)), one step of size k:
//!
//! ```text
//!   [M + kθA] φⁿ⁺¹ = [M − k(1 − θ)A] φⁿ,     A_ij = ∫ (u·∇φ_j) φ_i
//! ```
//!
//! (with a consistent mass matrix). **Boundary:** at outflow Galerkin needs nothing. At
//! inflow (u·n < 0 at a boundary node) the hyperbolic problem needs data; the standalone
//! driver by default holds φ there at its old value ([`Inflow::HoldOld`], Dirichlet rows
//! through `Assembler::set_constrained`): what enters is fluid with the level-set value it
//! had, which keeps the inflow boundary positive. [`Inflow::Free`] imposes nothing (the
//! boundary values are then whatever the discrete equation gives); measured with clipping
//! (flat φ = band far away) that lets Galerkin ripples at the inflow boundary cross zero and
//! make spurious solid within a quarter turn of the rotation test, which the held inflow
//! prevents. The scenes keep the solid away from the boundary.

// The redistancings and the schedule of reinitialisation: a sub-module, since they use the
// level set's own items (φ's dofs, the brute-force distance) and it uses them.
pub mod redistance;

use self::redistance::{ReinitSchedule, Reinitialiser};
use crate::fem::assembly::{Assembler, CellContext, CellKernel};
use crate::fem::dofmap::{DofMap, Field, FieldDofs, FieldSet, LocalLayout};
use crate::fem::mesh::QuadMesh;
use crate::fem::quadrature::QuadratureRule;
use crate::linsolve::{LinearSolver, LinearSolverError};
use crate::solid::interface::zero_level_segments;
use crate::sparse::CscMatrix;

/// The name of the level-set field in a dof map.
pub const PHI: &str = "phi";

/// Why a level-set operation was refused.
#[derive(Debug, thiserror::Error)]
pub enum LevelSetError {
    #[error("the dof map has no field `{0}` (the level set must be a Q2 field named `phi`)")]
    MissingField(String),
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("invalid level-set parameter: {0}")]
    Parameter(String),
    #[error("level-set transport: {0}")]
    Solver(#[from] LinearSolverError),
}

/// The level-set field of a dof map (a Q2 field, [`Field::Phi`]).
pub fn phi_field(dofs: &DofMap) -> Result<&FieldDofs, LevelSetError> {
    dofs.get(Field::Phi)
        .ok_or_else(|| LevelSetError::MissingField(PHI.to_string()))
}

fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), LevelSetError> {
    if expected != got {
        return Err(LevelSetError::Length {
            what,
            expected,
            got,
        });
    }
    Ok(())
}

/// The nodal values of φ (one per Q2 node) inside the global vector `x`.
pub fn phi_nodal<'a>(dofs: &DofMap, x: &'a [f64]) -> Result<&'a [f64], LevelSetError> {
    let f = phi_field(dofs)?;
    check_len("global vector", dofs.n_dofs, x.len())?;
    Ok(&x[f.offset..f.offset + f.len])
}

/// The nodal values of φ inside `x`, writable.
pub fn phi_nodal_mut<'a>(dofs: &DofMap, x: &'a mut [f64]) -> Result<&'a mut [f64], LevelSetError> {
    let f = phi_field(dofs)?.clone();
    check_len("global vector", dofs.n_dofs, x.len())?;
    Ok(&mut x[f.offset..f.offset + f.len])
}

/// A disk-shaped solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disk {
    pub centre: [f64; 2],
    pub radius: f64,
}

/// Signed distance to the union of `disks`: min over disks of |x − c| − r (thesis §3.1;
/// exact outside all disks and inside each one, where the disks do not overlap).
pub fn signed_distance_to_disks(p: [f64; 2], disks: &[Disk]) -> f64 {
    disks
        .iter()
        .map(|d| (p[0] - d.centre[0]).hypot(p[1] - d.centre[1]) - d.radius)
        .fold(f64::INFINITY, f64::min)
}

/// The disks with their images under the periodic translations of `mesh` (±t for each
/// pair, and the sums of two pairs): the signed distance to them is the distance on the
/// periodic domain, so φ starts periodic and smooth across the seam (the distance to the
/// disks alone jumps there, and Galerkin transport turns that kink into ripples that reach
/// the interface). Without periodic pairs: the disks themselves.
pub fn with_periodic_images(mesh: &QuadMesh, disks: &[Disk]) -> Vec<Disk> {
    let mut shifts = vec![[0.0, 0.0]];
    for pair in &mesh.periodic {
        let t = pair.translation;
        let before = shifts.clone();
        for s in before {
            shifts.push([s[0] + t[0], s[1] + t[1]]);
            shifts.push([s[0] - t[0], s[1] - t[1]]);
        }
    }
    shifts
        .iter()
        .flat_map(|s| {
            disks.iter().map(move |d| Disk {
                centre: [d.centre[0] + s[0], d.centre[1] + s[1]],
                radius: d.radius,
            })
        })
        .collect()
}

/// Sets φ in `x` to the nodal Q2 interpolant of the signed distance to `disks`.
pub fn initialise(dofs: &DofMap, x: &mut [f64], disks: &[Disk]) -> Result<(), LevelSetError> {
    if disks.is_empty() {
        return Err(LevelSetError::Parameter(
            "no disk to initialise from".into(),
        ));
    }
    if let Some(d) = disks.iter().find(|d| {
        !(d.radius.is_finite() && d.radius > 0.0 && d.centre.iter().all(|c| c.is_finite()))
    }) {
        return Err(LevelSetError::Parameter(format!(
            "disk {d:?} needs a positive radius and a finite centre"
        )));
    }
    let phi = phi_nodal_mut(dofs, x)?;
    for (v, p) in phi.iter_mut().zip(&dofs.q2_coords) {
        *v = signed_distance_to_disks(*p, disks);
    }
    Ok(())
}

/// How the transport is stabilised.
///
/// Both stabilised variants use τ = δ·[(2/k)² + (2|u|/h)²]^(−1/2) (the usual time-dependent
/// SUPG parameter, Shakib–Hughes form without diffusion) with h = √|K| / 2 (cell size over
/// the polynomial degree of Q2) and u the velocity of the old time level, so τ does not
/// depend on the unknowns and the Jacobian stays exact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Stabilisation {
    /// Plain Galerkin, the thesis' eq. (3.2.1).
    #[default]
    Galerkin,
    /// Streamline-upwind Petrov–Galerkin: the whole residual (time difference and
    /// advection) is also tested with τ u·∇w; consistent, so the exact solution satisfies it.
    Supg { delta: f64 },
    /// Streamline diffusion: only τ (u·∇φ)(u·∇w) is added; not consistent (it smears an
    /// interface that is not a straight streamline), kept for comparison.
    StreamlineDiffusion { delta: f64 },
}

/// Where the transport kernel reads the velocity.
#[derive(Clone, Copy)]
pub enum Velocity<'a> {
    /// Data: nodal Q2 values on the mesh' Q2 nodes, frozen over the step (the thesis
    /// formulation: φ is transported after the flow step).
    Nodal {
        u1: &'a [f64],
        u2: &'a [f64],
        /// `DofMap::cell_q2_nodes` of the mesh.
        cell_nodes: &'a [[usize; 9]],
    },
    /// Unknowns of the same system at these local offsets: uⁿ⁺¹ in the implicit part,
    /// uⁿ (`CellContext::old`) in the explicit part; the Jacobian then has the u-columns
    /// kθ ∫ φ_b ∂_iφ (w + τ u·∇w).
    Unknowns { u1_local: usize, u2_local: usize },
    /// A given velocity field u(x, t) (pure transport), evaluated at the quadrature points
    /// at the new and the old time of the step.
    Function {
        u: &'a (dyn Fn([f64; 2], f64) -> [f64; 2] + Sync),
        t_new: f64,
        t_old: f64,
    },
}

/// One θ-step of the level-set equation on a cell (thesis eq. (3.2.1)), multiplied by k:
///
/// ```text
///   R_a = ∫ [(φ − φⁿ) + kθ uⁿ⁺¹·∇φ + k(1 − θ) uⁿ·∇φⁿ] w_a
///         + stabilisation
///         + kλ ∫ [(n·∇φ)(n·∇w_a) − n·∇w_a]          (implicit reinitialisation)
/// ```
///
/// The last line is thesis eq. (3.3.4) (penalty λ, units length²/time), implicit in φ with
/// n = ∇φⁿ/|∇φⁿ| from the old level (so the step stays linear); it drives |∇φ| towards 1
/// along the normal. The kernel writes only the rows of φ (local offset `phi_local` of a
/// `local_len`-long cell vector), so it composes with other kernels of a monolithic system.
#[derive(Clone, Copy)]
pub struct TransportKernel<'a> {
    pub local_len: usize,
    pub phi_local: usize,
    pub velocity: Velocity<'a>,
    /// Step size k.
    pub step: f64,
    pub theta: f64,
    pub stabilisation: Stabilisation,
    /// λ of the implicit reinitialisation, thesis eq. (3.3.4); None: no penalty term.
    pub penalty: Option<f64>,
}

#[inline]
fn q2_value_and_gradient(
    local: &[f64],
    off: usize,
    v: &[f64; 9],
    g: &[[f64; 2]; 9],
) -> (f64, [f64; 2]) {
    let mut out = (0.0, [0.0; 2]);
    for a in 0..9 {
        let c = local[off + a];
        out.0 += c * v[a];
        out.1[0] += c * g[a][0];
        out.1[1] += c * g[a][1];
    }
    out
}

impl<'a> TransportKernel<'a> {
    /// The φ rows of a monolithic system with the cell layout `layout` (which has u₁, u₂
    /// and φ): the velocity is that system's unknowns.
    pub fn coupled(
        layout: &LocalLayout,
        step: f64,
        theta: f64,
        stabilisation: Stabilisation,
        penalty: Option<f64>,
    ) -> Self {
        Self {
            local_len: layout.len(),
            phi_local: layout.of(Field::Phi),
            velocity: Velocity::Unknowns {
                u1_local: layout.of(Field::U1),
                u2_local: layout.of(Field::U2),
            },
            step,
            theta,
            stabilisation,
            penalty,
        }
    }

    /// The transport of φ alone (a φ-only dof map) with a given velocity.
    pub fn alone(
        velocity: Velocity<'a>,
        step: f64,
        theta: f64,
        stabilisation: Stabilisation,
        penalty: Option<f64>,
    ) -> Self {
        Self {
            local_len: 9,
            phi_local: 0,
            velocity,
            step,
            theta,
            stabilisation,
            penalty,
        }
    }
}

impl TransportKernel<'_> {
    /// uⁿ⁺¹ and uⁿ at quadrature point `q` of the cell.
    #[inline]
    fn velocities(
        &self,
        ctx: &CellContext,
        x: &[f64],
        v: &[f64; 9],
        at: [f64; 2],
    ) -> ([f64; 2], [f64; 2]) {
        match self.velocity {
            Velocity::Nodal { u1, u2, cell_nodes } => {
                let nodes = &cell_nodes[ctx.cell];
                let mut u = [0.0; 2];
                for a in 0..9 {
                    u[0] += u1[nodes[a]] * v[a];
                    u[1] += u2[nodes[a]] * v[a];
                }
                (u, u)
            }
            Velocity::Unknowns { u1_local, u2_local } => {
                let (mut un, mut uo) = ([0.0; 2], [0.0; 2]);
                for a in 0..9 {
                    un[0] += x[u1_local + a] * v[a];
                    un[1] += x[u2_local + a] * v[a];
                    uo[0] += ctx.old[u1_local + a] * v[a];
                    uo[1] += ctx.old[u2_local + a] * v[a];
                }
                (un, uo)
            }
            Velocity::Function { u, t_new, t_old } => (u(at, t_new), u(at, t_old)),
        }
    }
}

impl TransportKernel<'_> {
    /// τ of the SUPG and of the streamline-diffusion term (one of them zero) for the local
    /// speed |u| and cell size h, see [`Stabilisation`].
    #[inline]
    fn tau(&self, speed: f64, h: f64) -> (f64, f64) {
        let tau =
            |delta: f64| delta / ((2.0 / self.step).powi(2) + (2.0 * speed / h).powi(2)).sqrt();
        match self.stabilisation {
            Stabilisation::Galerkin => (0.0, 0.0),
            Stabilisation::Supg { delta } => (tau(delta), 0.0),
            Stabilisation::StreamlineDiffusion { delta } => (0.0, tau(delta)),
        }
    }
}

impl CellKernel for TransportKernel<'_> {
    fn local_len(&self) -> usize {
        self.local_len
    }

    fn evaluate(&self, ctx: &CellContext, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        // the whole residual only: this kernel does not split its terms
        debug_assert_eq!(ctx.terms, crate::fem::assembly::Terms::All);
        debug_assert!(
            ctx.old.len() >= self.local_len,
            "a θ-step needs the old state"
        );
        let (k, theta, p0, nl) = (self.step, self.theta, self.phi_local, self.local_len);
        let area: f64 = ctx.points.iter().map(|p| p.jxw).sum();
        let h = 0.5 * area.sqrt();
        let mut jac = jac;
        for (q, pg) in ctx.points.iter().enumerate() {
            let v = &ctx.q2_values[q];
            let g = &pg.grad;
            let w = pg.jxw;
            let (phi, dphi) = q2_value_and_gradient(x, p0, v, g);
            let (phi_old, dphi_old) = q2_value_and_gradient(ctx.old, p0, v, g);
            let (u_new, u_old) = self.velocities(ctx, x, v, pg.x);
            let speed = u_old[0].hypot(u_old[1]);
            let (ts, td) = self.tau(speed, h);
            let adv = k * theta * (u_new[0] * dphi[0] + u_new[1] * dphi[1])
                + k * (1.0 - theta) * (u_old[0] * dphi_old[0] + u_old[1] * dphi_old[1]);
            let res = phi - phi_old + adv;
            let gn = dphi_old[0].hypot(dphi_old[1]);
            let n = if gn > 1e-12 {
                [dphi_old[0] / gn, dphi_old[1] / gn]
            } else {
                [0.0; 2]
            };
            let lam = self.penalty.unwrap_or(0.0);
            let n_dphi = n[0] * dphi[0] + n[1] * dphi[1];
            // streamline derivative and normal derivative of each basis function
            let mut sa = [0.0; 9];
            let mut na = [0.0; 9];
            for a in 0..9 {
                sa[a] = u_old[0] * g[a][0] + u_old[1] * g[a][1];
                na[a] = n[0] * g[a][0] + n[1] * g[a][1];
            }
            for a in 0..9 {
                let test = v[a] + ts * sa[a];
                r[p0 + a] +=
                    w * (res * test + td * adv * sa[a] + k * lam * (n_dphi * na[a] - na[a]));
            }
            if let Some(jm) = jac.as_deref_mut() {
                for a in 0..9 {
                    let test = v[a] + ts * sa[a];
                    let row = (p0 + a) * nl;
                    for b in 0..9 {
                        let adv_b = k * theta * (u_new[0] * g[b][0] + u_new[1] * g[b][1]);
                        jm[row + p0 + b] += w
                            * ((v[b] + adv_b) * test
                                + td * adv_b * sa[a]
                                + k * lam * na[b] * na[a]);
                    }
                    if let Velocity::Unknowns { u1_local, u2_local } = self.velocity {
                        for b in 0..9 {
                            let c = w * k * theta * v[b] * (test + td * sa[a]);
                            jm[row + u1_local + b] += c * dphi[0];
                            jm[row + u2_local + b] += c * dphi[1];
                        }
                    }
                }
            }
        }
    }
}

/// Reinitialisation of φ (thesis §3.3).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Reinitialisation {
    #[default]
    None,
    /// Brute-force redistancing (thesis §3.3.1): the zero-level segments of the cut cells
    /// (marching squares on a `subdivisions`² sub-grid per cell, crossings at the exact Q2
    /// roots); every node is reset to its distance to the nearest segment, keeping its
    /// sign, where the distance is taken to the foot point on the Q2 zero set of that
    /// segment's cell (Newton projection from the chord's closest point), so the chord error
    /// does not shrink the solid. The thesis resets the fluid nodes only; we reset all
    /// (SPEC §3). Cost O(N·M) for N nodes and M segments.
    BruteForce { subdivisions: usize },
    /// Implicit (penalty) reinitialisation, thesis eq. (3.3.4): a term of the transport
    /// step itself (see [`TransportKernel`]), λ in length²/time.
    ///
    /// Stability: with n lagged from φⁿ, a perturbation δ of a field with |∇φ| ≠ 1 tilts n
    /// by ∇δ/|∇φ|, and the term acts on δ as an *explicit* tangential diffusion of strength
    /// λ(1 − 1/|∇φ|). The step is then stable only for kλ(1 − 1/|∇φ|) ≲ c h² (measured: on
    /// [−1, 1]² at level 3 with φ = 2x, k = 0.1, λ = 1, round-off grew ×15 per step). For a
    /// near-distance field (|∇φ| ≈ 1) the limit is loose.
    Implicit { lambda: f64 },
    /// Clipping (thesis §4.2.2, Fig. 59): φ held at ±band outside the band |φ| < band.
    Clipping { band: f64 },
    /// Brute-force redistancing with the nearest segment from an R*-tree over the
    /// segments, O(N log M) ([`redistance::nearest_segment_distance_fast`]);
    /// the same values as `BruteForce`.
    FastBruteForce { subdivisions: usize },
    /// The band of cut cells as `FastBruteForce`, the other nodes by fast marching on the
    /// Q2 node lattice, O(N log N) ([`redistance::fast_marching`]).
    FastMarching { subdivisions: usize },
}

impl Reinitialisation {
    pub fn validate(&self) -> Result<(), LevelSetError> {
        match *self {
            Reinitialisation::BruteForce { subdivisions: 0 }
            | Reinitialisation::FastBruteForce { subdivisions: 0 }
            | Reinitialisation::FastMarching { subdivisions: 0 } => Err(LevelSetError::Parameter(
                "redistancing needs ≥ 1 subdivision".into(),
            )),
            Reinitialisation::Implicit { lambda } if !(lambda >= 0.0 && lambda.is_finite()) => {
                Err(LevelSetError::Parameter(format!(
                    "implicit reinitialisation needs λ ≥ 0, got {lambda}"
                )))
            }
            Reinitialisation::Clipping { band } if !(band > 0.0 && band.is_finite()) => Err(
                LevelSetError::Parameter(format!("clipping needs a positive band, got {band}")),
            ),
            _ => Ok(()),
        }
    }

    /// A short label for tables ("none", "brute-force", "implicit", "clipping").
    pub fn label(&self) -> &'static str {
        match self {
            Reinitialisation::None => "none",
            Reinitialisation::BruteForce { .. } => "brute-force",
            Reinitialisation::Implicit { .. } => "implicit",
            Reinitialisation::Clipping { .. } => "clipping",
            Reinitialisation::FastBruteForce { .. } => "fast-brute-force",
            Reinitialisation::FastMarching { .. } => "fast-marching",
        }
    }
}

/// What a reinitialisation did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReinitReport {
    /// Zero-level segments found (brute force).
    pub segments: usize,
    /// Nodes whose value changed.
    pub changed: usize,
    /// Whether the schedule's trigger fired ([`redistance::Reinitialiser`]).
    pub fired: bool,
}

/// Applies the post-step part of `method` to φ in `x`: a redistancing or clipping.
/// `None` and `Implicit` (which acts inside the transport step) leave φ unchanged.
/// Brute force with no interface in the field leaves φ unchanged too.
pub fn reinitialise(
    mesh: &QuadMesh,
    dofs: &DofMap,
    x: &mut [f64],
    method: Reinitialisation,
) -> Result<ReinitReport, LevelSetError> {
    method.validate()?;
    let phi = phi_nodal_mut(dofs, x)?;
    let mut report = ReinitReport::default();
    match method {
        Reinitialisation::None | Reinitialisation::Implicit { .. } => {}
        Reinitialisation::FastBruteForce { subdivisions } => {
            report = redistance::nearest_segment_distance_fast(mesh, dofs, phi, subdivisions);
        }
        Reinitialisation::FastMarching { subdivisions } => {
            report = redistance::fast_marching(mesh, dofs, phi, subdivisions);
        }
        Reinitialisation::BruteForce { subdivisions } => {
            let segments = zero_level_segments(mesh, dofs, phi, subdivisions);
            report.segments = segments.len();
            if segments.is_empty() {
                return Ok(report);
            }
            let cells = redistance::cut_cells(mesh, dofs, phi, &segments);
            let groups = segment_groups(&segments);
            let mut bounds = vec![0.0; groups.len()];
            for (v, p) in phi.iter_mut().zip(&dofs.q2_coords) {
                // groups (the segments of one cell) by the lower bound |p − c| − r of their
                // bounding circle: the nearest first, then only those that can still win
                let mut first = 0;
                for (g, grp) in groups.iter().enumerate() {
                    bounds[g] = (p[0] - grp.centre[0]).hypot(p[1] - grp.centre[1]) - grp.radius;
                    if bounds[g] < bounds[first] {
                        first = g;
                    }
                }
                let (mut best, mut at) = (f64::INFINITY, 0);
                let visit = |g: usize, best: &mut f64, at: &mut usize| {
                    for k in groups[g].range.clone() {
                        let d = segments[k].distance(*p);
                        if d < *best {
                            *best = d;
                            *at = k;
                        }
                    }
                };
                visit(first, &mut best, &mut at);
                for g in 0..groups.len() {
                    if g != first && bounds[g] < best {
                        visit(g, &mut best, &mut at);
                    }
                }
                // the chord is within O(h_sub²) of the curve; the foot point on the Q2 zero
                // set removes that bias (chords of a convex solid lie inside it, so chord
                // distances alone shrink the solid at every redistancing)
                let d = redistance::foot_distance(&cells, &segments[at], *p, best);
                let new = if *v < 0.0 { -d } else { d };
                if new != *v {
                    report.changed += 1;
                }
                *v = new;
            }
        }
        Reinitialisation::Clipping { band } => {
            for v in phi.iter_mut() {
                let new = v.clamp(-band, band);
                if new != *v {
                    report.changed += 1;
                }
                *v = new;
            }
        }
    }
    Ok(report)
}

/// What the standalone transport does at inflow boundary nodes (u·n < 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Inflow {
    /// φ held at its old value (a Dirichlet row).
    #[default]
    HoldOld,
    /// Nothing imposed.
    Free,
}

/// A run of consecutive segments (those of one cell) with a circle that contains them.
struct SegmentGroup {
    range: std::ops::Range<usize>,
    centre: [f64; 2],
    radius: f64,
}

/// Groups the segments cell by cell (they are produced cell after cell), for the pruning
/// of brute-force redistancing: a node at distance ≥ best from a group's circle need not
/// look at its segments. With G cut cells this makes the O(N·M) loop O(N·(G + M/G·few)).
fn segment_groups(segments: &[crate::solid::interface::Segment]) -> Vec<SegmentGroup> {
    let mut groups = Vec::new();
    let mut start = 0;
    while start < segments.len() {
        let cell = segments[start].cell;
        let mut end = start;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        while end < segments.len() && segments[end].cell == cell {
            for q in [segments[end].a, segments[end].b] {
                for d in 0..2 {
                    lo[d] = lo[d].min(q[d]);
                    hi[d] = hi[d].max(q[d]);
                }
            }
            end += 1;
        }
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let radius = 0.5 * (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        groups.push(SegmentGroup {
            range: start..end,
            centre,
            radius,
        });
        start = end;
    }
    groups
}

/// Options of the standalone transport.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransportOptions {
    pub inflow: Inflow,
    /// Step size k.
    pub step: f64,
    /// θ of the one-step scheme (½: Crank–Nicolson, the thesis' default; 1: backward Euler).
    pub theta: f64,
    pub stabilisation: Stabilisation,
    pub reinitialisation: Reinitialisation,
    /// When the post-step reinitialisation is applied, and the area correction.
    pub schedule: ReinitSchedule,
    /// Gauss points per direction in assembly (4: exact for the Q2 × linear-velocity
    /// transport integrand on affine cells, with room for the SUPG terms).
    pub quadrature: usize,
}

impl TransportOptions {
    /// Crank–Nicolson, Galerkin, no reinitialisation.
    pub fn crank_nicolson(step: f64) -> Self {
        Self {
            inflow: Inflow::HoldOld,
            step,
            theta: 0.5,
            stabilisation: Stabilisation::Galerkin,
            reinitialisation: Reinitialisation::None,
            schedule: ReinitSchedule::default(),
            quadrature: 4,
        }
    }

    fn validate(&self) -> Result<(), LevelSetError> {
        if !(self.step > 0.0 && self.step.is_finite()) {
            return Err(LevelSetError::Parameter(format!(
                "time step must be positive, got {}",
                self.step
            )));
        }
        if !(0.0..=1.0).contains(&self.theta) {
            return Err(LevelSetError::Parameter(format!(
                "θ must lie in [0, 1], got {}",
                self.theta
            )));
        }
        if self.quadrature == 0 {
            return Err(LevelSetError::Parameter(
                "quadrature needs ≥ 1 point".into(),
            ));
        }
        match self.stabilisation {
            Stabilisation::Supg { delta } | Stabilisation::StreamlineDiffusion { delta }
                if !(delta >= 0.0 && delta.is_finite()) =>
            {
                return Err(LevelSetError::Parameter(format!(
                    "stabilisation δ must be ≥ 0, got {delta}"
                )))
            }
            _ => {}
        }
        self.reinitialisation.validate()?;
        self.schedule.validate()
    }
}

/// What one transport step cost and did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Whether the system matrix was assembled and factorised in this step.
    pub factorised: bool,
    pub assembly_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    pub reinit: ReinitReport,
}

/// The standalone level-set transport: assembles (thesis eq. (3.2.1)) on a φ-only dof map
/// of the mesh (the Q2 node numbering is the same for every field layout) and solves with a
/// [`LinearSolver`]. The factorisation is kept while the velocity and the options stay the
/// same; the implicit reinitialisation changes the matrix every step (n from φⁿ), so it
/// refactorises every step.
pub struct LevelSetTransport {
    assembler: Assembler,
    solver: Box<dyn LinearSolver>,
    matrix: CscMatrix,
    options: TransportOptions,
    u1: Vec<f64>,
    u2: Vec<f64>,
    factored: bool,
    /// Boundary Q2 nodes with the sum of the outward unit normals of their boundary edges.
    boundary_normals: Vec<(usize, [f64; 2])>,
    /// Nodes held at inflow for the current velocity.
    inflow_nodes: Vec<usize>,
    /// The post-step reinitialisation with its schedule and cost.
    reinitialiser: Reinitialiser,
}

/// Outward normals of the boundary edges, summed per Q2 node (vertices and midpoints), by
/// the node numbering of `dofs`. The parts of periodic pairs are not boundaries of the
/// domain and have no inflow.
pub(crate) fn boundary_normals(mesh: &QuadMesh, dofs: &DofMap) -> Vec<(usize, [f64; 2])> {
    let nv = mesh.vertices.len();
    let mut cell_of_edge = vec![usize::MAX; mesh.edges.len()];
    for (c, edges) in mesh.cell_edges.iter().enumerate() {
        for &e in edges {
            cell_of_edge[e] = c;
        }
    }
    let mut sum: std::collections::BTreeMap<usize, [f64; 2]> = Default::default();
    for (e, b) in mesh.edge_boundary.iter().enumerate() {
        if b.is_none_or(|part| mesh.is_periodic_part(part)) || cell_of_edge[e] == usize::MAX {
            continue;
        }
        let [a, bb] = mesh.edges[e];
        let (pa, pb) = (mesh.vertices[a], mesh.vertices[bb]);
        let d = [pb[0] - pa[0], pb[1] - pa[1]];
        let len = d[0].hypot(d[1]);
        let mut n = [d[1] / len, -d[0] / len];
        // orient away from the centre of the cell that owns the edge
        let centre = mesh.cell_geometry(cell_of_edge[e])[8];
        let mid = [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])];
        if n[0] * (mid[0] - centre[0]) + n[1] * (mid[1] - centre[1]) < 0.0 {
            n = [-n[0], -n[1]];
        }
        for node in [a, bb, nv + e] {
            let s = sum.entry(dofs.q2_node(node)).or_insert([0.0; 2]);
            s[0] += n[0];
            s[1] += n[1];
        }
    }
    sum.into_iter().collect()
}

impl LevelSetTransport {
    /// A transport on `mesh` with zero velocity until [`Self::set_velocity`].
    pub fn new(
        mesh: &QuadMesh,
        options: TransportOptions,
        solver: Box<dyn LinearSolver>,
    ) -> Result<Self, LevelSetError> {
        options.validate()?;
        let dofs = DofMap::new(mesh, &FieldSet::level_set());
        let n = dofs.n_q2_nodes;
        let normals = boundary_normals(mesh, &dofs);
        let assembler =
            Assembler::new(mesh, dofs, QuadratureRule::gauss_square(options.quadrature));
        let matrix = assembler.new_matrix();
        Ok(Self {
            assembler,
            solver,
            matrix,
            options,
            u1: vec![0.0; n],
            u2: vec![0.0; n],
            factored: false,
            boundary_normals: normals,
            inflow_nodes: Vec::new(),
            reinitialiser: Reinitialiser::new(options.reinitialisation, options.schedule),
        })
    }

    /// The post-step reinitialisation (its counters: calls and seconds).
    pub fn reinitialiser(&self) -> &Reinitialiser {
        &self.reinitialiser
    }

    pub fn options(&self) -> &TransportOptions {
        &self.options
    }

    /// Changes the options (the next step refactorises).
    pub fn set_options(&mut self, options: TransportOptions) -> Result<(), LevelSetError> {
        options.validate()?;
        if options.quadrature != self.options.quadrature {
            return Err(LevelSetError::Parameter(
                "the quadrature is fixed when the transport is built".into(),
            ));
        }
        self.options = options;
        self.reinitialiser.method = options.reinitialisation;
        self.reinitialiser.schedule = options.schedule;
        self.update_inflow();
        self.factored = false;
        Ok(())
    }

    /// The nodes held at inflow for the current velocity and options.
    pub fn inflow_nodes(&self) -> &[usize] {
        &self.inflow_nodes
    }

    fn update_inflow(&mut self) {
        self.inflow_nodes = match self.options.inflow {
            Inflow::Free => Vec::new(),
            Inflow::HoldOld => self
                .boundary_normals
                .iter()
                .filter(|(k, n)| self.u1[*k] * n[0] + self.u2[*k] * n[1] < 0.0)
                .map(|(k, _)| *k)
                .collect(),
        };
        self.assembler.set_constrained(&self.inflow_nodes);
    }

    /// The transporting velocity as Q2 nodal values (u₁, u₂ on `DofMap::q2_coords`); the
    /// next step refactorises.
    pub fn set_velocity(&mut self, u1: &[f64], u2: &[f64]) -> Result<(), LevelSetError> {
        let n = self.u1.len();
        check_len("velocity u1", n, u1.len())?;
        check_len("velocity u2", n, u2.len())?;
        self.u1.copy_from_slice(u1);
        self.u2.copy_from_slice(u2);
        self.update_inflow();
        self.factored = false;
        Ok(())
    }

    /// One step for φ inside `x` (a vector of `dofs`, a dof map of the same mesh that has a
    /// Q2 field `phi`), followed by the post-step reinitialisation of the options.
    pub fn step(
        &mut self,
        mesh: &QuadMesh,
        dofs: &DofMap,
        x: &mut [f64],
    ) -> Result<StepReport, LevelSetError> {
        check_len("Q2 nodes of the dof map", self.u1.len(), dofs.n_q2_nodes)?;
        let old = phi_nodal(dofs, x)?.to_vec();
        // the reference area of an area correction is taken from the first φ seen
        let old_full = if self.reinitialiser.needs_reference_area() {
            x.to_vec()
        } else {
            Vec::new()
        };
        let opts = self.options;
        let penalty = match opts.reinitialisation {
            Reinitialisation::Implicit { lambda } => Some(lambda),
            _ => None,
        };
        let kernel = TransportKernel {
            local_len: 9,
            phi_local: 0,
            velocity: Velocity::Nodal {
                u1: &self.u1,
                u2: &self.u2,
                cell_nodes: &self.assembler.dofs.cell_q2_nodes,
            },
            step: opts.step,
            theta: opts.theta,
            stabilisation: opts.stabilisation,
            penalty,
        };
        let mut report = StepReport::default();
        let mut r = vec![0.0; old.len()];
        let t0 = std::time::Instant::now();
        let refactor = !self.factored || penalty.is_some();
        if refactor {
            self.assembler.residual_and_jacobian_with_old(
                &kernel,
                &old,
                &old,
                &mut r,
                &mut self.matrix,
            );
        } else {
            self.assembler
                .residual_with_old(&kernel, &old, &old, &mut r);
        }
        report.assembly_s = t0.elapsed().as_secs_f64();
        if refactor {
            let t = std::time::Instant::now();
            self.factored = false;
            self.solver.factor(&self.matrix)?;
            self.factored = true;
            report.factorised = true;
            report.factor_s = t.elapsed().as_secs_f64();
        }
        // the step is linear: φⁿ⁺¹ = φⁿ − J⁻¹ R(φⁿ) exactly
        let t = std::time::Instant::now();
        self.solver.solve_in_place(&mut r)?;
        report.solve_s = t.elapsed().as_secs_f64();
        let phi = phi_nodal_mut(dofs, x)?;
        for ((p, o), d) in phi.iter_mut().zip(&old).zip(&r) {
            *p = o - d;
        }
        report.reinit = self.reinitialiser.after_substep(mesh, dofs, x, &old_full)?;
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linsolve::default_solver;
    use crate::solid::interface::{interface_polylines, solid_moments, AreaQuadrature};
    use std::f64::consts::PI;

    fn full_dofs(mesh: &QuadMesh) -> DofMap {
        // φ deliberately not the first field
        DofMap::new(
            mesh,
            &FieldSet::new(&[Field::U1, Field::U2, Field::P, Field::Phi]),
        )
    }

    #[test]
    fn phi_is_found_through_its_field_offset() {
        let mesh = QuadMesh::square_pm1(2);
        let dofs = full_dofs(&mesh);
        let mut x = vec![7.0; dofs.n_dofs];
        let disk = Disk {
            centre: [0.1, 0.0],
            radius: 0.5,
        };
        initialise(&dofs, &mut x, &[disk]).unwrap();
        let off = dofs.field(PHI).unwrap().offset;
        assert!(x[..off].iter().all(|v| *v == 7.0), "other fields untouched");
        let phi = phi_nodal(&dofs, &x).unwrap();
        for (v, p) in phi.iter().zip(&dofs.q2_coords) {
            assert!((v - ((p[0] - 0.1).hypot(p[1]) - 0.5)).abs() < 1e-15);
        }
        // errors, not panics, for bad input
        let no_phi = DofMap::new(&mesh, &FieldSet::new(&[Field::U1]));
        assert!(matches!(
            phi_nodal(&no_phi, &x),
            Err(LevelSetError::MissingField(_))
        ));
        assert!(matches!(
            phi_nodal(&dofs, &x[1..]),
            Err(LevelSetError::Length { .. })
        ));
        assert!(initialise(&dofs, &mut x, &[]).is_err());
    }

    /// The kernel's Jacobian against central differences, with the velocity as unknowns
    /// (the composed, monolithic use) and every term switched on.
    #[test]
    fn kernel_jacobian_matches_central_differences() {
        let mesh = QuadMesh::distorted_unit_square(2);
        let dofs = full_dofs(&mesh);
        let geo = crate::fem::cell_map::CellGeometry::new(&mesh, QuadratureRule::gauss_square(4));
        let nl = dofs.local_len();
        let phi_local = dofs.field(PHI).unwrap().local_offset;
        for stab in [
            Stabilisation::Galerkin,
            Stabilisation::Supg { delta: 1.0 },
            Stabilisation::StreamlineDiffusion { delta: 0.7 },
        ] {
            let kernel = TransportKernel {
                local_len: nl,
                phi_local,
                velocity: Velocity::Unknowns {
                    u1_local: 0,
                    u2_local: 9,
                },
                step: 0.1,
                theta: 0.5,
                stabilisation: stab,
                penalty: Some(0.05),
            };
            let c = 6;
            let old: Vec<f64> = (0..nl).map(|i| ((i * 5 % 7) as f64 - 3.0) * 0.21).collect();
            let ctx = CellContext {
                cell: c,
                points: geo.cell(c),
                q2_values: &geo.tables.values,
                centre: geo.centres[c],
                old: &old,
                terms: crate::fem::assembly::Terms::All,
            };
            let x: Vec<f64> = (0..nl)
                .map(|i| ((i * 7 % 11) as f64 - 5.0) * 0.13)
                .collect();
            let (mismatch, r) = crate::fem::assembly::relative_fd_mismatch(&kernel, &ctx, &x, 1e-6);
            assert!(mismatch < 1e-8, "{stab:?}: {mismatch}");
            // only the φ rows are written
            for i in (0..nl).filter(|i| !(phi_local..phi_local + 9).contains(i)) {
                assert_eq!(r[i], 0.0);
            }
        }
    }

    /// The kernel composed into a multi-field system (velocity as unknowns, φ not the first
    /// field) gives the same step as the standalone driver: with the u, p rows constrained
    /// the monolithic Newton step changes φ alone.
    #[test]
    fn composed_kernel_matches_the_standalone_driver() {
        let mesh = QuadMesh::distorted_unit_square(3);
        let dofs = full_dofs(&mesh);
        let mut x = vec![0.0; dofs.n_dofs];
        initialise(
            &dofs,
            &mut x,
            &[Disk {
                centre: [0.5, 0.45],
                radius: 0.2,
            }],
        )
        .unwrap();
        let u1: Vec<f64> = dofs.q2_coords.iter().map(|p| 0.5 - p[1]).collect();
        let u2: Vec<f64> = dofs.q2_coords.iter().map(|p| p[0] * p[0] - 0.3).collect();
        let (f1, f2) = (dofs.field("u1").unwrap(), dofs.field("u2").unwrap());
        x[f1.offset..f1.offset + f1.len].copy_from_slice(&u1);
        x[f2.offset..f2.offset + f2.len].copy_from_slice(&u2);
        let k = 0.05;
        let stab = Stabilisation::Supg { delta: 1.0 };
        // standalone
        let mut standalone = x.clone();
        let options = TransportOptions {
            inflow: Inflow::Free,
            stabilisation: stab,
            ..TransportOptions::crank_nicolson(k)
        };
        let mut t = LevelSetTransport::new(&mesh, options, default_solver()).unwrap();
        t.set_velocity(&u1, &u2).unwrap();
        t.step(&mesh, &dofs, &mut standalone).unwrap();
        // composed: the same kernel on the full dof map
        let mut asm = Assembler::new(&mesh, dofs.clone(), QuadratureRule::gauss_square(4));
        let phi = phi_field(&dofs).unwrap().clone();
        let others: Vec<usize> = (0..dofs.n_dofs)
            .filter(|i| !(phi.offset..phi.offset + phi.len).contains(i))
            .collect();
        asm.set_constrained(&others);
        let kernel = TransportKernel {
            local_len: dofs.local_len(),
            phi_local: phi.local_offset,
            velocity: Velocity::Unknowns {
                u1_local: f1.local_offset,
                u2_local: f2.local_offset,
            },
            step: k,
            theta: 0.5,
            stabilisation: stab,
            penalty: None,
        };
        let mut r = vec![0.0; dofs.n_dofs];
        let mut jac = asm.new_matrix();
        asm.residual_and_jacobian_with_old(&kernel, &x, &x, &mut r, &mut jac);
        let mut lu = default_solver();
        lu.factor(&jac).unwrap();
        lu.solve_in_place(&mut r).unwrap();
        let composed: Vec<f64> = x.iter().zip(&r).map(|(a, d)| a - d).collect();
        let worst = composed
            .iter()
            .zip(&standalone)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "composed and standalone differ by {worst}");
        // and φ did move
        let moved = (phi.offset..phi.offset + phi.len)
            .map(|i| (composed[i] - x[i]).abs())
            .fold(0.0, f64::max);
        assert!(moved > 1e-3);
    }

    struct Rotation {
        centroid_error: f64,
        area_change: f64,
        steps_factorised: usize,
    }

    /// One full turn of u = ω(−y, x) on [−1, 1]² of a disk r = 0.25 centred at (0.4, 0).
    fn rotate_once(
        level: usize,
        steps: usize,
        stab: Stabilisation,
        reinit: Reinitialisation,
    ) -> Rotation {
        let mesh = QuadMesh::square_pm1(level);
        let dofs = full_dofs(&mesh);
        let disk = Disk {
            centre: [0.4, 0.0],
            radius: 0.25,
        };
        let mut x = vec![0.0; dofs.n_dofs];
        initialise(&dofs, &mut x, &[disk]).unwrap();
        let omega = 2.0 * PI;
        let u1: Vec<f64> = dofs.q2_coords.iter().map(|p| -omega * p[1]).collect();
        let u2: Vec<f64> = dofs.q2_coords.iter().map(|p| omega * p[0]).collect();
        let options = TransportOptions {
            stabilisation: stab,
            reinitialisation: reinit,
            ..TransportOptions::crank_nicolson(1.0 / steps as f64)
        };
        let mut t = LevelSetTransport::new(&mesh, options, default_solver()).unwrap();
        t.set_velocity(&u1, &u2).unwrap();
        let q = AreaQuadrature::default();
        let a0 = solid_moments(&mesh, &dofs, phi_nodal(&dofs, &x).unwrap(), q);
        let mut factorised = 0;
        for _ in 0..steps {
            factorised += t.step(&mesh, &dofs, &mut x).unwrap().factorised as usize;
        }
        let a1 = solid_moments(&mesh, &dofs, phi_nodal(&dofs, &x).unwrap(), q);
        Rotation {
            centroid_error: (a1.centroid[0] - a0.centroid[0])
                .hypot(a1.centroid[1] - a0.centroid[1]),
            area_change: (a1.area - a0.area) / a0.area,
            steps_factorised: factorised,
        }
    }

    /// Level 4, Crank–Nicolson, 96 steps per turn: what is left after one turn is mostly
    /// the phase error of CN (the errors at 48 steps are ~10× larger, at level 5 the same),
    /// measured at 1.7e-3 (centroid) and −0.7 % (area) for Galerkin.
    #[test]
    fn rigid_rotation_returns_the_disk_to_its_start() {
        for (stab, reinit) in [
            (Stabilisation::Galerkin, Reinitialisation::None),
            (Stabilisation::Supg { delta: 1.0 }, Reinitialisation::None),
            (
                Stabilisation::Galerkin,
                Reinitialisation::BruteForce { subdivisions: 8 },
            ),
            (
                Stabilisation::Galerkin,
                Reinitialisation::Implicit { lambda: 0.01 },
            ),
        ] {
            let r = rotate_once(4, 96, stab, reinit);
            let expect_factorisations = if matches!(reinit, Reinitialisation::Implicit { .. }) {
                96
            } else {
                1
            };
            assert_eq!(
                r.steps_factorised, expect_factorisations,
                "{stab:?} {reinit:?}"
            );
            assert!(
                r.centroid_error < 5e-3 && r.area_change.abs() < 1e-2,
                "{stab:?} {reinit:?}: centroid moved by {:.3e}, area changed by {:.3e}",
                r.centroid_error,
                r.area_change
            );
        }
    }

    #[test]
    fn brute_force_redistancing_makes_a_distance_function_and_keeps_the_interface() {
        let mesh = QuadMesh::square_pm1(4);
        let dofs = full_dofs(&mesh);
        let mut x = vec![0.0; dofs.n_dofs];
        {
            let phi = phi_nodal_mut(&dofs, &mut x).unwrap();
            for (v, p) in phi.iter_mut().zip(&dofs.q2_coords) {
                *v = 2.0 * (p[0].hypot(p[1]) - 0.5);
            }
        }
        let q = AreaQuadrature::default();
        let a0 = solid_moments(&mesh, &dofs, phi_nodal(&dofs, &x).unwrap(), q).area;
        let rep = reinitialise(
            &mesh,
            &dofs,
            &mut x,
            Reinitialisation::BruteForce { subdivisions: 8 },
        )
        .unwrap();
        assert!(rep.segments > 0 && rep.changed > 0);
        let phi = phi_nodal(&dofs, &x).unwrap();
        // nodal values are now the distance |x| − 0.5 up to the distance between the discrete
        // and the exact interface (Q2 interpolation error, 1.3e-4 at level 4, see
        // interface::tests)
        let worst = phi
            .iter()
            .zip(&dofs.q2_coords)
            .map(|(v, p)| (v - (p[0].hypot(p[1]) - 0.5)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 3e-4, "distance error {worst}");
        // |∇φ| ≈ 1 near the interface, by differences along the radius at the nodes
        let grad = |p: [f64; 2]| {
            let e = 1e-4;
            let f = |q: [f64; 2]| crate::fem::probe::evaluate(&mesh, &dofs, &x, PHI, q).unwrap();
            let gx = (f([p[0] + e, p[1]]) - f([p[0] - e, p[1]])) / (2.0 * e);
            let gy = (f([p[0], p[1] + e]) - f([p[0], p[1] - e])) / (2.0 * e);
            gx.hypot(gy)
        };
        for k in 0..8 {
            let a = 0.37 + k as f64 * 0.7;
            for r in [0.4, 0.5, 0.6] {
                let g = grad([r * a.cos(), r * a.sin()]);
                assert!((g - 1.0).abs() < 0.02, "|∇φ| = {g} at r = {r}");
            }
        }
        let a1 = solid_moments(&mesh, &dofs, phi, q).area;
        assert!((a1 - a0).abs() / a0 < 1e-3, "area {a0} → {a1}");
    }

    /// With clipping the far field is flat (φ = band); without inflow data Galerkin ripples
    /// at the inflow boundary cross zero and make spurious solid there (measured: a second
    /// curve at (1, 0.93) after 24 of 96 steps at level 4); holding the inflow values keeps
    /// one curve.
    #[test]
    fn held_inflow_keeps_clipping_free_of_spurious_curves() {
        let count = |inflow: Inflow| {
            let mesh = QuadMesh::square_pm1(4);
            let dofs = DofMap::new(&mesh, &FieldSet::level_set());
            let mut x = vec![0.0; dofs.n_dofs];
            let disk = Disk {
                centre: [0.4, 0.0],
                radius: 0.25,
            };
            initialise(&dofs, &mut x, &[disk]).unwrap();
            let omega = 2.0 * PI;
            let u1: Vec<f64> = dofs.q2_coords.iter().map(|p| -omega * p[1]).collect();
            let u2: Vec<f64> = dofs.q2_coords.iter().map(|p| omega * p[0]).collect();
            let options = TransportOptions {
                inflow,
                reinitialisation: Reinitialisation::Clipping { band: 0.2 },
                ..TransportOptions::crank_nicolson(1.0 / 96.0)
            };
            let mut t = LevelSetTransport::new(&mesh, options, default_solver()).unwrap();
            t.set_velocity(&u1, &u2).unwrap();
            // the rotation enters through half of the boundary
            let nb = t.boundary_normals.len();
            let held = t.inflow_nodes().len();
            if inflow == Inflow::HoldOld {
                assert!(held > nb / 3 && held < 2 * nb / 3, "{held} of {nb}");
            }
            for _ in 0..30 {
                t.step(&mesh, &dofs, &mut x).unwrap();
            }
            interface_polylines(&mesh, &dofs, &x, 4).len()
        };
        assert_eq!(count(Inflow::HoldOld), 1);
        assert!(
            count(Inflow::Free) > 1,
            "the free inflow boundary did not misbehave"
        );
    }

    /// The penalty of thesis eq. (3.3.4) alone (u = 0) on a steepened planar distance
    /// φ = 2x on [−½, ½]²: n = e_x is constant, so φ_t = λ ∂ₓ(∂ₓφ − 1) is a heat equation
    /// for the excess gradient g = ∂ₓφ − 1 with g = 0 (natural condition) at x = ±½; g
    /// decays like exp(−λπ²t) and, φ being odd, the interface x = 0 does not move. kλ is kept
    /// inside the stability limit of the lagged normal (see [`Reinitialisation::Implicit`]).
    /// (On a disk the term λ∇·n = λ/|x| moves the interface: the drawback the thesis names,
    /// §3.3.2.)
    #[test]
    fn implicit_penalty_relaxes_a_planar_gradient_to_one() {
        let mesh = QuadMesh::rectangle([-0.5, 0.5], [-0.5, 0.5], 1, 1).refined(3);
        let dofs = full_dofs(&mesh);
        let mut x = vec![0.0; dofs.n_dofs];
        {
            let phi = phi_nodal_mut(&dofs, &mut x).unwrap();
            for (v, p) in phi.iter_mut().zip(&dofs.q2_coords) {
                *v = 2.0 * p[0];
            }
        }
        let options = TransportOptions {
            reinitialisation: Reinitialisation::Implicit { lambda: 0.05 },
            ..TransportOptions::crank_nicolson(0.02)
        };
        let mut t = LevelSetTransport::new(&mesh, options, default_solver()).unwrap();
        for _ in 0..500 {
            t.step(&mesh, &dofs, &mut x).unwrap();
        }
        let f = |q: [f64; 2]| crate::fem::probe::evaluate(&mesh, &dofs, &x, PHI, q).unwrap();
        let e = 1e-4;
        for px in [-0.4, -0.15, 0.0, 0.22, 0.45] {
            for py in [-0.35, 0.05, 0.3] {
                let g = (f([px + e, py]) - f([px - e, py])) / (2.0 * e);
                // after t = 10, exp(−0.05 π² · 10) ≈ 7e-3 of the slowest mode remains
                assert!((g - 1.0).abs() < 2e-2, "∂ₓφ = {g} at ({px}, {py})");
            }
            assert!(
                f([0.0, px]).abs() < 1e-10,
                "the interface moved: φ(0, {px}) = {}",
                f([0.0, px])
            );
        }
    }

    #[test]
    fn clipping_leaves_the_band_unchanged() {
        let mesh = QuadMesh::square_pm1(3);
        let dofs = full_dofs(&mesh);
        let mut x = vec![0.0; dofs.n_dofs];
        initialise(
            &dofs,
            &mut x,
            &[Disk {
                centre: [0.0, 0.0],
                radius: 0.5,
            }],
        )
        .unwrap();
        let before = phi_nodal(&dofs, &x).unwrap().to_vec();
        let band = 0.2;
        let rep = reinitialise(&mesh, &dofs, &mut x, Reinitialisation::Clipping { band }).unwrap();
        let after = phi_nodal(&dofs, &x).unwrap().to_vec();
        let mut clipped = 0;
        for (b, a) in before.iter().zip(&after) {
            if b.abs() <= band {
                assert_eq!(a, b);
            } else {
                assert_eq!(*a, band * b.signum());
                clipped += 1;
            }
        }
        assert_eq!(clipped, rep.changed);
        assert!(clipped > 0);
        assert!(reinitialise(
            &mesh,
            &dofs,
            &mut x,
            Reinitialisation::Clipping { band: -1.0 }
        )
        .is_err());
        let lines = interface_polylines(&mesh, &dofs, &after, 4);
        assert_eq!(lines.len(), 1);
    }
}
