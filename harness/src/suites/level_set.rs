//! Suite `levelset-area` (SPEC §3, §5): the area of the solid measured on the Q2
//! level set, against πr² and against the thesis' Table 4.1, and what one rigid rotation
//! does to it with each reinitialisation of thesis §3.3.
//!
//! * t = 0: the cylinder-shear disk (r = 0.5 at the origin, [−1, 1]², SPEC §4), φ the Q2
//!   interpolant of the signed distance, area by sub-cell integration
//!   (`interface::solid_moments`). The thesis' A(t = 0) column (ParaView "Integrate
//!   Variables") is shown beside ours.
//! * Rotation: u = 2π(−y, x), one turn (T = 1) in `STEPS` Crank–Nicolson steps of a disk
//!   r = 0.25 centred at (0.4, 0) (a disk at the origin would not move). Per method: the
//!   change of the area against its t = 0 value and the distance the centroid moved.
//!   Galerkin transport for every reinitialisation, and SUPG without one for comparison.
//!
//! φ lives in the full model's dof map (u₁, u₂, p, B₁₁, B₁₂, B₂₂, φ), so `ndof` is the
//! thesis' count and φ is addressed through its field offset.

use std::f64::consts::PI;
use std::time::Instant;

use eulerfsi::fem::dofmap::{DofMap, FieldSet};
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::solid::interface::{
    interface_polylines, solid_moments, AreaQuadrature, SolidMoments,
};
use eulerfsi::solid::level_set::{
    initialise, phi_nodal, Disk, LevelSetTransport, Reinitialisation, Stabilisation,
    TransportOptions,
};
use serde::ser::{Serialize, SerializeMap, Serializer};

use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{make_solver, HarnessError, Levels};
use crate::progress::Progress;
use crate::results::{Bound, Meta, SuiteResult};

/// Crank–Nicolson steps per turn.
pub const STEPS: usize = 96;

/// Thesis Table 4.1, A(t = 0) per level (SPEC §4).
const THESIS_AREA_T0: [(usize, f64); 4] = [(3, 0.7222), (4, 0.7700), (5, 0.7815), (6, 0.7841)];

/// The full model's fields (thesis Table 4.1 counts): the blended formulation's, which
/// carry φ in the system.
fn full_model(mesh: &QuadMesh) -> DofMap {
    let blended = eulerfsi::solid::elastic::Formulation::Blended {
        epsilon: 0.0,
        relax_time: None,
    };
    DofMap::new(mesh, &blended.fields())
}

/// The methods of the rotation columns: (column label, stabilisation, reinitialisation).
fn methods() -> Vec<(&'static str, Stabilisation, Reinitialisation)> {
    vec![
        ("none", Stabilisation::Galerkin, Reinitialisation::None),
        (
            "brute_force",
            Stabilisation::Galerkin,
            Reinitialisation::BruteForce { subdivisions: 8 },
        ),
        (
            "implicit",
            Stabilisation::Galerkin,
            Reinitialisation::Implicit { lambda: 0.01 },
        ),
        (
            "clipping",
            Stabilisation::Galerkin,
            Reinitialisation::Clipping { band: 0.2 },
        ),
        (
            "supg",
            Stabilisation::Supg { delta: 1.0 },
            Reinitialisation::None,
        ),
        (
            "sd",
            Stabilisation::StreamlineDiffusion { delta: 1.0 },
            Reinitialisation::None,
        ),
    ]
}

struct Rotation {
    area_change_pct: f64,
    /// Interface curves after the turn (1 unless spurious zero levels appeared).
    curves: usize,
    centroid_err: f64,
    /// Mean seconds per step after the first (no refactorisation unless implicit).
    step_s: f64,
    factor_s: f64,
    reinit_s: f64,
}

fn rotate(
    mesh: &QuadMesh,
    dofs: &DofMap,
    stab: Stabilisation,
    reinit: Reinitialisation,
    solver: &str,
) -> Result<Rotation, HarnessError> {
    let disk = Disk {
        centre: [0.4, 0.0],
        radius: 0.25,
    };
    let mut x = vec![0.0; dofs.n_dofs];
    initialise(dofs, &mut x, &[disk])?;
    let omega = 2.0 * PI;
    let u1: Vec<f64> = dofs.q2_coords.iter().map(|p| -omega * p[1]).collect();
    let u2: Vec<f64> = dofs.q2_coords.iter().map(|p| omega * p[0]).collect();
    let options = TransportOptions {
        stabilisation: stab,
        reinitialisation: reinit,
        ..TransportOptions::crank_nicolson(1.0 / STEPS as f64)
    };
    let phi_only = DofMap::new(mesh, &FieldSet::level_set());
    let mut t = LevelSetTransport::new(mesh, options, make_solver(solver, &phi_only)?)?;
    t.set_velocity(&u1, &u2)?;
    let q = AreaQuadrature::default();
    let a0 = solid_moments(mesh, dofs, phi_nodal(dofs, &x)?, q);
    let (mut step_s, mut factor_s, mut reinit_s) = (0.0, 0.0, 0.0);
    for n in 0..STEPS {
        let start = Instant::now();
        let rep = t.step(mesh, dofs, &mut x)?;
        let total = start.elapsed().as_secs_f64();
        factor_s += rep.factor_s;
        let transport = rep.assembly_s + rep.factor_s + rep.solve_s;
        reinit_s += total - transport;
        if n > 0 {
            step_s += transport;
        }
    }
    let a1: SolidMoments = solid_moments(mesh, dofs, phi_nodal(dofs, &x)?, q);
    let per = |s: f64, n: usize| s / n.max(1) as f64;
    let curves = interface_polylines(mesh, dofs, phi_nodal(dofs, &x)?, 4).len();
    Ok(Rotation {
        curves,
        area_change_pct: 100.0 * (a1.area - a0.area) / a0.area,
        centroid_err: (a1.centroid[0] - a0.centroid[0]).hypot(a1.centroid[1] - a0.centroid[1]),
        step_s: per(step_s, STEPS - 1),
        factor_s: per(factor_s, 1),
        reinit_s: per(reinit_s, STEPS),
    })
}

/// One level: the area at t = 0 and the rotation by every method.
#[derive(Debug, Clone)]
pub struct LevelSetRow {
    pub level: usize,
    pub ndof: usize,
    pub nel: usize,
    pub h: f64,
    /// Seconds of the area integration at t = 0.
    pub area_s: f64,
    pub area_t0: f64,
    pub err_t0_pct: f64,
    /// Thesis Table 4.1, where it has the level.
    pub thesis_area_t0: Option<f64>,
    pub thesis_err_t0_pct: Option<f64>,
    /// Per method (its column label), in [`methods`] order.
    pub rotations: Vec<(&'static str, RotationColumns)>,
    /// A transport step with the factorisation reused, and the one factorisation
    /// (method `none`).
    pub step_s: f64,
    pub factor_s: f64,
    /// One brute-force redistancing (method `brute_force`).
    pub brute_force_s: f64,
    /// A step that refactorises (method `implicit`).
    pub implicit_step_s: f64,
}

/// The columns of one method: `rot_<method>_area_pct` etc.
#[derive(Debug, Clone, Copy)]
pub struct RotationColumns {
    /// Signed change of the area over the turn, %.
    pub area_pct: f64,
    pub centroid_err: f64,
    pub curves: usize,
}

/// The row's columns, a method's as `rot_<method>_area_pct`, `rot_<method>_area_err_pct`
/// (|area_pct|), `rot_<method>_centroid_err`, `rot_<method>_curves`: the methods are data
/// ([`methods`]), their columns named from it.
impl Serialize for LevelSetRow {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut m = serializer.serialize_map(None)?;
        m.serialize_entry("level", &self.level)?;
        m.serialize_entry("ndof", &self.ndof)?;
        m.serialize_entry("nel", &self.nel)?;
        m.serialize_entry("h", &self.h)?;
        m.serialize_entry("area_s", &self.area_s)?;
        m.serialize_entry("area_t0", &self.area_t0)?;
        m.serialize_entry("err_t0_pct", &self.err_t0_pct)?;
        if let Some(a) = self.thesis_area_t0 {
            m.serialize_entry("thesis_area_t0", &a)?;
        }
        if let Some(e) = self.thesis_err_t0_pct {
            m.serialize_entry("thesis_err_t0_pct", &e)?;
        }
        for (label, r) in &self.rotations {
            m.serialize_entry(&format!("rot_{label}_area_pct"), &r.area_pct)?;
            m.serialize_entry(&format!("rot_{label}_area_err_pct"), &r.area_pct.abs())?;
            m.serialize_entry(&format!("rot_{label}_centroid_err"), &r.centroid_err)?;
            m.serialize_entry(&format!("rot_{label}_curves"), &r.curves)?;
        }
        m.serialize_entry("step_s", &self.step_s)?;
        m.serialize_entry("factor_s", &self.factor_s)?;
        m.serialize_entry("brute_force_s", &self.brute_force_s)?;
        m.serialize_entry("implicit_step_s", &self.implicit_step_s)?;
        m.end()
    }
}

pub fn run(levels: Levels, solver: &str, verbose: bool) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new("levelset-area");
    let exact = PI * 0.25;
    let methods = methods();
    // a rotation costs about 4^level
    let units = |level: usize| 1u64 << (2 * level);
    let pb = Progress::new(
        "levelset-area",
        levels.iter().map(units).sum::<u64>() * methods.len() as u64,
    );
    for level in levels.iter() {
        let mesh = QuadMesh::square_pm1(level);
        let dofs = full_model(&mesh);
        let mut x = vec![0.0; dofs.n_dofs];
        initialise(
            &dofs,
            &mut x,
            &[Disk {
                centre: [0.0, 0.0],
                radius: 0.5,
            }],
        )?;
        let t = Instant::now();
        let m = solid_moments(
            &mesh,
            &dofs,
            phi_nodal(&dofs, &x)?,
            AreaQuadrature::default(),
        );
        let area_s = t.elapsed().as_secs_f64();
        let thesis = THESIS_AREA_T0
            .iter()
            .find(|(l, _)| *l == level)
            .map(|(_, a)| *a);
        let mut row = LevelSetRow {
            level,
            ndof: dofs.n_dofs,
            nel: mesh.n_cells(),
            h: 2.0 / (1usize << level) as f64,
            area_s,
            area_t0: m.area,
            err_t0_pct: 100.0 * (m.area - exact).abs() / exact,
            thesis_area_t0: thesis,
            thesis_err_t0_pct: thesis.map(|a| 100.0 * (a - exact).abs() / exact),
            rotations: Vec::new(),
            step_s: f64::NAN,
            factor_s: f64::NAN,
            brute_force_s: f64::NAN,
            implicit_step_s: f64::NAN,
        };
        for (label, stab, reinit) in &methods {
            pb.set_message(format!("level {level}, {label}"));
            let r = rotate(&mesh, &dofs, *stab, *reinit, solver)?;
            if verbose {
                pb.println(format!(
                    "level {level} {label}: area {:+.4} %, centroid {:.2e}, {} curve(s)",
                    r.area_change_pct, r.centroid_err, r.curves
                ));
            }
            row.rotations.push((
                label,
                RotationColumns {
                    area_pct: r.area_change_pct,
                    centroid_err: r.centroid_err,
                    curves: r.curves,
                },
            ));
            match *label {
                "none" => {
                    row.step_s = r.step_s;
                    row.factor_s = r.factor_s;
                }
                "brute_force" => row.brute_force_s = r.reinit_s,
                "implicit" => row.implicit_step_s = r.step_s,
                _ => {}
            }
            pb.inc(units(level));
        }
        result.push_row(&row);
    }
    pb.finish_and_clear();
    let mut errors = vec!["err_t0_pct".to_string()];
    for (label, _, _) in &methods {
        errors.push(format!("rot_{label}_area_err_pct"));
        errors.push(format!("rot_{label}_centroid_err"));
    }
    result.set_meta(Meta {
        key_columns: vec!["level"],
        error_columns: errors,
        time_columns: vec![
            "area_s",
            "step_s",
            "factor_s",
            "brute_force_s",
            "implicit_step_s",
        ],
        h_column: Some("h"),
        title: "Level set: area of the solid".into(),
        description: format!(
            "Area of the disk r = 0.5 on [−1, 1]² from the Q2 interpolant of the signed \
             distance, integrated by adaptive sub-cell quadrature with root-found height \
             functions (err_t0_pct against πr² = 0.785398), beside the thesis' Table 4.1 \
             A(t = 0) (ParaView). Then one rigid rotation u = 2π(−y, x) (T = 1, {STEPS} \
             Crank–Nicolson steps) of a disk r = 0.25 at (0.4, 0): rot_<method>_area_pct is \
             the signed change of its area, rot_<method>_centroid_err how far its centroid \
             moved. Methods: Galerkin transport with no reinitialisation (none), brute-force \
             redistancing after every step (8×8 sub-cells, foot points on the Q2 zero set), \
             implicit penalty reinitialisation (λ = 0.01), clipping at |φ| = 0.2, SUPG \
             (δ = 1) and streamline diffusion (sd, δ = 1) without reinitialisation; \
             rot_<method>_curves counts the interface curves after the turn (more than one: \
             spurious zero levels). Times: step_s a transport step with the \
             factorisation reused, factor_s the one factorisation, brute_force_s one \
             redistancing, implicit_step_s a step that refactorises (the penalty's normal \
             changes every step)."
        ),
        ..Meta::default()
    });
    Ok(result)
}

/// Suite `levelset-area`.
pub struct LevelSetArea;

impl Suite for LevelSetArea {
    fn name(&self) -> &'static str {
        "levelset-area"
    }
    fn description(&self) -> &'static str {
        "the solid's area on the Q2 level set, and one rigid rotation with each reinitialisation"
    }
    /// Nightly: levels 3–6; quick: 3–4.
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let last = if plan.is_quick() { 4 } else { 6 };
        vec![SuiteOptions::on(Levels { first: 3, last }, plan)]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        run(
            o.levels.unwrap_or(Levels { first: 3, last: 6 }),
            &o.solver,
            o.verbose,
        )
    }
    /// None: the areas are compared with the baseline and the thesis, not bounded.
    fn bounds(&self, _: &SuiteResult) -> Vec<Bound> {
        Vec::new()
    }
}
