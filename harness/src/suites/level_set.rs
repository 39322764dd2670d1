//! Suite `levelset-area` (SPEC §3, §5; issue #4): the area of the solid measured on the Q2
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

use eulerfsi::dofmap::{DofMap, FieldKind};
use eulerfsi::interface::{interface_polylines, solid_moments, AreaQuadrature, SolidMoments};
use eulerfsi::level_set::{
    initialise, phi_nodal, Disk, LevelSetTransport, Reinitialisation, Stabilisation,
    TransportOptions,
};
use eulerfsi::mesh::QuadMesh;
use serde_json::json;

use super::{make_solver, HarnessError, Levels};
use crate::results::{Row, SuiteResult};

/// Crank–Nicolson steps per turn.
pub const STEPS: usize = 96;

/// Thesis Table 4.1, A(t = 0) per level (SPEC §4).
const THESIS_AREA_T0: [(usize, f64); 4] = [(3, 0.7222), (4, 0.7700), (5, 0.7815), (6, 0.7841)];

/// The full model's fields (thesis Table 4.1 counts): the blended formulation's, which
/// carry φ in the system.
fn full_model(mesh: &QuadMesh) -> DofMap {
    let blended = eulerfsi::elastic::Formulation::Blended {
        epsilon: 0.0,
        relax_time: 1.0,
    };
    DofMap::new(mesh, &eulerfsi::fluid_solid::fluid_solid_fields(blended))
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
    let phi_only = DofMap::new(mesh, &[("phi", FieldKind::Q2)]);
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

pub fn run(levels: Levels, solver: &str, verbose: bool) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new("levelset-area");
    let exact = PI * 0.25;
    let methods = methods();
    let pb = super::progress(
        (levels.last - levels.first + 1) * methods.len(),
        "levelset-area",
    );
    for level in levels.iter() {
        let mesh = QuadMesh::square_pm1(level);
        let dofs = full_model(&mesh);
        let mut row = Row::new();
        row.insert("level".into(), json!(level));
        row.insert("ndof".into(), json!(dofs.n_dofs));
        row.insert("nel".into(), json!(mesh.n_cells()));
        row.insert("h".into(), json!(2.0 / (1usize << level) as f64));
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
        row.insert("area_s".into(), json!(t.elapsed().as_secs_f64()));
        row.insert("area_t0".into(), json!(m.area));
        row.insert(
            "err_t0_pct".into(),
            json!(100.0 * (m.area - exact).abs() / exact),
        );
        if let Some((_, a)) = THESIS_AREA_T0.iter().find(|(l, _)| *l == level) {
            row.insert("thesis_area_t0".into(), json!(a));
            row.insert(
                "thesis_err_t0_pct".into(),
                json!(100.0 * (a - exact).abs() / exact),
            );
        }
        for (label, stab, reinit) in &methods {
            pb.set_message(format!("level {level}, {label}"));
            let r = rotate(&mesh, &dofs, *stab, *reinit, solver)?;
            if verbose {
                eprintln!(
                    "level {level} {label}: area {:+.4} %, centroid {:.2e}, {} curve(s)",
                    r.area_change_pct, r.centroid_err, r.curves
                );
            }
            row.insert(format!("rot_{label}_area_pct"), json!(r.area_change_pct));
            row.insert(
                format!("rot_{label}_area_err_pct"),
                json!(r.area_change_pct.abs()),
            );
            row.insert(format!("rot_{label}_centroid_err"), json!(r.centroid_err));
            row.insert(format!("rot_{label}_curves"), json!(r.curves));
            if *label == "none" {
                row.insert("step_s".into(), json!(r.step_s));
                row.insert("factor_s".into(), json!(r.factor_s));
            }
            if *label == "brute_force" {
                row.insert("brute_force_s".into(), json!(r.reinit_s));
            }
            if *label == "implicit" {
                row.insert("implicit_step_s".into(), json!(r.step_s));
            }
            pb.inc(1);
        }
        result.rows.push(row);
    }
    pb.finish_and_clear();
    let mut errors = vec!["err_t0_pct".to_string()];
    for (label, _, _) in &methods {
        errors.push(format!("rot_{label}_area_err_pct"));
        errors.push(format!("rot_{label}_centroid_err"));
    }
    let meta = &mut result.meta;
    meta.insert("key_columns".into(), json!(["level"]));
    meta.insert("error_columns".into(), json!(errors));
    meta.insert(
        "time_columns".into(),
        json!([
            "area_s",
            "step_s",
            "factor_s",
            "brute_force_s",
            "implicit_step_s"
        ]),
    );
    meta.insert("h_column".into(), json!("h"));
    meta.insert("title".into(), json!("Level set: area of the solid"));
    meta.insert(
        "description".into(),
        json!(format!(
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
        )),
    );
    Ok(result)
}
