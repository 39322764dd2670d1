//! Suite `dfg-2d1` (SPEC §5): the DFG "flow around a cylinder" benchmark 2D-1
//! (Schäfer & Turek 1996), steady, Re = 20.
//!
//! Channel [0, 2.2] × [0, 0.41], cylinder of radius 0.05 at (0.2, 0.2) with the exact circle
//! followed by refinement (isoparametric Q2 on the cylinder), parabolic inflow
//! U(y) = 4 U_max y (H − y)/H² with U_max = 0.3, do-nothing outflow, ν = 10⁻³, ρ = 1.
//!
//! Drag and lift from the volume formulation (Babuška & Miller 1984; John 2004): with v the
//! discrete function that is e_x (e_y) at the cylinder's nodes and zero at all others,
//! F = −R(u_h, p_h; v), the momentum residual without the boundary rows removed.
//! C = 2F/(ρ Ū² D) with Ū = 2U_max/3 = 0.2, D = 0.1. Δp = p(0.15, 0.2) − p(0.25, 0.2).

use std::io;
use std::path::Path;
use std::time::Instant;

use eulerfsi::discretisation::Discretisation;
use eulerfsi::fem::coarse_meshes::DfgChannelMesh;
use eulerfsi::fem::dofmap::Field;
use eulerfsi::fem::probe;
use eulerfsi::flow::boundary::VelocityBc;
use eulerfsi::flow::forces::force_coefficients;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::flow::steady::SteadyFlow;
use eulerfsi::newton::{Forcing, JacobianUpdate, NewtonReport, NewtonSettings};
use serde::Serialize;
use serde_json::{json, Map};

use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{make_solver, reference, HarnessError, Levels};
use crate::plots::{heat_map, save, PlotFile};
use crate::progress::Progress;
use crate::results::{f64_array, Bound, Meta, SuiteResult};

const H: f64 = 0.41;
const U_MAX: f64 = 0.3;
const NU: f64 = 1e-3;

fn inflow(p: [f64; 2], _t: f64) -> [f64; 2] {
    [4.0 * U_MAX * p[1] * (H - p[1]) / (H * H), 0.0]
}

fn zero(_: [f64; 2], _t: f64) -> [f64; 2] {
    [0.0, 0.0]
}

/// The level on which the default mesh meets the issue-#3 targets (|C_D − ref|/ref ≤ 1e-4,
/// |C_L − ref|/ref ≤ 1e-3, |Δp − ref|/ref ≤ 1e-4).
pub const TARGET_LEVEL: usize = 3;

/// The bound on |C_D − ref|/ref at [`TARGET_LEVEL`] and finer, ten times tighter than the
/// issue-#3 target: the default mesh gives 4.6e-6 at level 3 and 2.9e-7 at level 4, so a
/// scale error of 1e-4 in the force (a wrong ρ, Ū or D in C = 2F/(ρŪ²D), a lost boundary
/// node) cannot hide in the tolerance.
pub const CD_TOLERANCE_FROM_TARGET_LEVEL: f64 = 1e-5;

/// Values of one level.
pub struct DfgValues {
    pub ndof: usize,
    pub cd: f64,
    pub cl: f64,
    pub dp: f64,
    pub newton_iters: usize,
    pub factorisations: usize,
    /// Krylov iterations in all (`JacobianUpdate::Krylov`).
    pub linear_iterations: usize,
    pub wall_s: f64,
    /// Of `wall_s`, the nested iteration's Newton solves on the coarser meshes.
    pub coarse_levels_s: f64,
    /// Of the finest mesh's Newton solve.
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    /// The jumps of p_h between the two cells that share each probe point (front, back):
    /// how much the choice of cell could move Δp.
    pub p_jump: [f64; 2],
    /// p_h at the front and back probe points (Δp is their difference).
    pub p_probe: [f64; 2],
    /// |u_h| on the [`SPEED_GRID`] (NaN outside the fluid).
    pub speed: Vec<f64>,
}

/// The grid of the velocity-magnitude picture: [0, 0.7] × [0, 0.41], (nx, ny) points.
/// Spacing 0.0025: 20 points across the cylinder's radius.
pub const SPEED_GRID: ([f64; 2], [f64; 2], usize, usize) = ([0.0, 0.7], [0.0, 0.41], 281, 165);

/// |u_h| at the points of a regular grid (x outer range, y, nx, ny), row-major with y outer;
/// NaN where no cell contains the point. Each cell is searched only for the grid points in
/// its bounding box, so the cost is one pass over the cells.
pub fn sample_speed(
    mesh: &eulerfsi::fem::mesh::QuadMesh,
    dofs: &eulerfsi::fem::dofmap::DofMap,
    x: &[f64],
    grid: ([f64; 2], [f64; 2], usize, usize),
) -> Vec<f64> {
    let (xr, yr, nx, ny) = grid;
    let (dx, dy) = (
        (xr[1] - xr[0]) / (nx - 1) as f64,
        (yr[1] - yr[0]) / (ny - 1) as f64,
    );
    let mut out = vec![f64::NAN; nx * ny];
    let (u1, u2) = (dofs.offset(Field::U1), dofs.offset(Field::U2));
    for c in 0..mesh.n_cells() {
        let nodes = mesh.cell_geometry(c);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for n in &nodes {
            for d in 0..2 {
                lo[d] = lo[d].min(n[d]);
                hi[d] = hi[d].max(n[d]);
            }
        }
        let i0 = ((lo[0] - xr[0]) / dx).ceil().max(0.0) as usize;
        let i1 = (((hi[0] - xr[0]) / dx).floor() as isize).min(nx as isize - 1);
        let j0 = ((lo[1] - yr[0]) / dy).ceil().max(0.0) as usize;
        let j1 = (((hi[1] - yr[0]) / dy).floor() as isize).min(ny as isize - 1);
        if i1 < 0 || j1 < 0 {
            continue;
        }
        for j in j0..=j1 as usize {
            for i in i0..=i1 as usize {
                if out[j * nx + i].is_finite() {
                    continue;
                }
                let p = [xr[0] + i as f64 * dx, yr[0] + j as f64 * dy];
                if let Some(s) = probe::locate_in_cell(mesh, c, p) {
                    let phi = eulerfsi::fem::element::q2::values(s);
                    let q = &dofs.cell_q2_nodes[c];
                    let a: f64 = (0..9).map(|k| phi[k] * x[u1 + q[k]]).sum();
                    let b: f64 = (0..9).map(|k| phi[k] * x[u2 + q[k]]).sum();
                    out[j * nx + i] = a.hypot(b);
                }
            }
        }
    }
    out
}

/// The values of the P1disc pressure at `p` in each cell that contains it.
fn pressure_per_cell(
    mesh: &eulerfsi::fem::mesh::QuadMesh,
    dofs: &eulerfsi::fem::dofmap::DofMap,
    x: &[f64],
    p: [f64; 2],
) -> Vec<f64> {
    let off = dofs.field("p").expect("flow has a pressure").offset;
    (0..mesh.n_cells())
        .filter(|&c| probe::locate_in_cell(mesh, c, p).is_some())
        .map(|c| {
            let psi = eulerfsi::fem::element::p1_disc::values(p, mesh.cell_geometry(c)[8]);
            (0..3).map(|k| psi[k] * x[off + 3 * c + k]).sum()
        })
        .collect()
}

/// How a 2D-1 level is solved.
#[derive(Debug, Clone)]
pub struct Dfg1Config {
    pub solver: String,
    /// How Newton renews its Jacobian (default: chord steps while ‖R‖ contracts by 0.3).
    pub jacobian: JacobianUpdate,
    /// Gauss points per direction.
    pub quadrature: usize,
    pub verbose: bool,
    /// The coarse mesh (SPEC §5; `--dfg-mesh`).
    pub mesh: DfgChannelMesh,
    /// Nested iteration: Newton on level ℓ starts from the prolongated solution of level
    /// ℓ − 1, itself computed so from level 0 (false: from zero but for the Dirichlet data).
    pub nested: bool,
}

impl Default for Dfg1Config {
    fn default() -> Self {
        Self {
            solver: "faer+sc".into(),
            // measured at level 3: 3 factorisations (8 Newton steps) instead of 5, 11.0 s
            // instead of 15.3 s, the same C_D, C_L, Δp to 3 digits of their errors
            jacobian: JacobianUpdate::WhileContracting { contraction: 0.3 },
            quadrature: eulerfsi::flow::navier_stokes::GAUSS_POINTS,
            verbose: false,
            mesh: DfgChannelMesh::default(),
            nested: true,
        }
    }
}

impl Dfg1Config {
    /// Newton's Jacobian update for `solver` where none is asked for: chord steps on a kept
    /// LU factorisation (see [`Dfg1Config::default`]); with the multigrid a fresh setup at
    /// every step, whose solves Newton's forcing term keeps short (level 4, W(2,2), one
    /// thread: 5 steps of 1–4 FGMRES iterations, 12 in all; chord steps on a kept setup
    /// solve each to below Newton's tolerance, 10 steps of 11.7).
    pub fn default_jacobian(solver: &str) -> JacobianUpdate {
        if eulerfsi::linsolve::multigrid::NAMES.contains(&solver) {
            JacobianUpdate::EveryStep
        } else {
            Self::default().jacobian
        }
    }
}

/// Newton's tolerance on ‖R‖₂ on the level whose values are reported. C_L, a hundredth of
/// C_D, is the value most sensitive to what Newton leaves: at 1e-11 two starts (nested or
/// from zero) or solvers (LU, multigrid) gave C_L 1.7e-7 apart relative at level 2; at 1e-13
/// the level-4 values of LU and multigrid agree to 5e-12 (C_L) and 3e-14 (C_D), for one
/// Newton step more at most (the residual reaches 1e-15 with LU, the rounding floor).
const ABS_TOL: f64 = 1e-13;

/// Newton's tolerance on the coarser levels of the nested iteration.
const COARSE_ABS_TOL: f64 = 1e-8;

/// The forcing term of an iterative solver's Newton steps (the multigrid's; LU solves
/// exactly): from a prolongated solution the first step is already in Newton's quadratic
/// region and is asked for 1e-4, so that the finest mesh takes two steps, not three (level
/// 4, W(2,2): 2 setups and 10 FGMRES iterations instead of 3 and 10).
fn nested_forcing(prolongated: bool) -> Forcing {
    if prolongated {
        Forcing::EisenstatWalkerFrom(1e-4)
    } else {
        Forcing::EisenstatWalker
    }
}

/// One level of 2D-1.
pub fn solve_level(level: usize, cfg: &Dfg1Config) -> Result<DfgValues, HarnessError> {
    let (solver, verbose) = (cfg.solver.as_str(), cfg.verbose);
    let t = Instant::now();
    let coarse_mesh = cfg
        .mesh
        .build()
        .map_err(|e| HarnessError::Other(format!("DFG coarse mesh: {e}")))?;
    let mut problem = SteadyFlow {
        nu: NU,
        convection: true,
        viscous: ViscousForm::Gradient,
        forcing: None,
        boundary: vec![
            ("inflow", VelocityBc::Dirichlet(&inflow)),
            ("wall", VelocityBc::Dirichlet(&zero)),
            ("cylinder", VelocityBc::Dirichlet(&zero)),
            ("outflow", VelocityBc::DoNothing),
        ],
        time: 0.0,
        quadrature: cfg.quadrature,
        newton: NewtonSettings {
            verbose,
            abs_tol: ABS_TOL,
            jacobian: cfg.jacobian,
            ..NewtonSettings::default()
        },
    };
    // nested iteration: Newton on each level from the prolongated solution of the one
    // below (the coarsest, or the only level without nesting, from zero but for the data)
    let first = if cfg.nested { 0 } else { level };
    let t_coarse = Instant::now();
    let mut coarse_levels_s = 0.0;
    let mut solved: Option<(Discretisation, Vec<f64>, NewtonReport)> = None;
    for l in first..=level {
        let finest = l == level;
        if finest {
            coarse_levels_s = t_coarse.elapsed().as_secs_f64();
        }
        let (disc, x0) = problem.discretise(&coarse_mesh.refined(l))?;
        let below = solved.take();
        let start = below
            .as_ref()
            .and_then(|(dc, xc, _)| problem.prolongated_start(dc, xc, &disc));
        // the level below is no longer needed once its solution is carried over
        drop(below);
        problem.newton.forcing = nested_forcing(start.is_some());
        // a coarse level is the next one's start: its discretisation error (above 1e-6
        // relative in C_D below level 4) is what the finer Newton removes, so rounding-level
        // convergence there would be work for nothing
        problem.newton.abs_tol = if finest { ABS_TOL } else { COARSE_ABS_TOL };
        let mut x = start.unwrap_or(x0);
        let mut lin = make_solver(solver, &disc.assembler.dofs)?;
        let newton = problem.solve_on(&disc, &mut x, lin.as_mut())?;
        solved = Some((disc, x, newton));
    }
    let (disc, x, newton) = solved.expect("the finest level is solved");
    let mesh = &disc.mesh;
    let asm = &disc.assembler;
    let dofs = &asm.dofs;
    // forces by the volume formulation
    let cyl = mesh
        .boundary_part("cylinder")
        .expect("the DFG mesh has a cylinder");
    let force = problem.force(&disc, &x, cyl);
    let [cd, cl] = force_coefficients(force, 1.0, 2.0 * U_MAX / 3.0, 0.1);
    let p = |pt| {
        probe::evaluate(mesh, dofs, &x, "p", pt)
            .ok_or_else(|| HarnessError::Other(format!("pressure probe {pt:?} outside the mesh")))
    };
    let p_probe = [p([0.15, 0.2])?, p([0.25, 0.2])?];
    let dp = p_probe[0] - p_probe[1];
    let jump = |pt| {
        let v = pressure_per_cell(mesh, dofs, &x, pt);
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let p_jump = [jump([0.15, 0.2]), jump([0.25, 0.2])];
    let speed = sample_speed(mesh, dofs, &x, SPEED_GRID);
    Ok(DfgValues {
        ndof: dofs.n_dofs,
        cd,
        cl,
        dp,
        newton_iters: newton.iterations,
        factorisations: newton.factorisations,
        linear_iterations: newton.linear_iterations,
        wall_s: t.elapsed().as_secs_f64(),
        coarse_levels_s,
        assemble_s: newton.assemble_s + disc.setup_s,
        factor_s: newton.factor_s,
        solve_s: newton.solve_s,
        p_jump,
        p_probe,
        speed,
    })
}

/// One level of the benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct DfgRow {
    pub level: usize,
    pub ndof: usize,
    /// The size of the cells along the cylinder.
    pub h: f64,
    pub cd: f64,
    pub cl: f64,
    pub dp: f64,
    /// Relative errors against the reference values.
    pub err_cd: f64,
    pub err_cl: f64,
    pub err_dp: f64,
    pub newton_iters: usize,
    pub factorisations: usize,
    /// With Krylov acceleration: FGMRES iterations, mean per Newton step (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_iterations: Option<f64>,
    pub wall_s: f64,
    /// Of `wall_s`: Newton on the coarser meshes of the nested iteration (the finest
    /// mesh's Newton starts from their prolongated solution; its own steps are the
    /// `newton_iters`, `factorisations` and the `*_s` columns after this one).
    pub coarse_levels_s: f64,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    pub p_jump_front: f64,
    pub p_jump_back: f64,
    pub p_front: f64,
    pub p_back: f64,
}

/// The issue-#3 accuracy targets of the finest level: (error column, target).
const TARGETS: [(&str, f64); 3] = [("err_cd", 1e-4), ("err_cl", 1e-3), ("err_dp", 1e-4)];

/// The summary key of C_D's largest error from the target level on.
fn cd_from_target_key() -> String {
    format!("err_cd_max_from_level_{TARGET_LEVEL}")
}

/// Whether the run reaches the level the default mesh meets the targets on: then they are
/// judged (`*_finest_ceiling`), else they are informative (`*_target`).
fn judged(result: &SuiteResult) -> bool {
    result
        .rows
        .iter()
        .filter_map(|r| r["level"].as_u64())
        .max()
        .is_some_and(|l| l as usize >= TARGET_LEVEL)
}

pub fn run(levels: Levels, cfg: &Dfg1Config) -> Result<SuiteResult, HarnessError> {
    let solver = cfg.solver.as_str();
    let refv = reference("dfg-2d1.json")?;
    let (cd_ref, cl_ref, dp_ref) = (
        refv["cd"].as_f64().unwrap_or(f64::NAN),
        refv["cl"].as_f64().unwrap_or(f64::NAN),
        refv["dp"].as_f64().unwrap_or(f64::NAN),
    );
    let mut result = SuiteResult::new("dfg-2d1");
    // a level costs about four times the one before
    let units = |level: usize| 1u64 << (2 * level);
    let pb = Progress::new("dfg-2d1", levels.iter().map(units).sum());
    let mut best: Option<(usize, f64)> = None;
    let mut finest_speed = None;
    for level in levels.iter() {
        pb.set_message(format!("level {level}"));
        let v = solve_level(level, cfg)?;
        let (ecd, ecl, edp) = (
            ((v.cd - cd_ref) / cd_ref).abs(),
            ((v.cl - cl_ref) / cl_ref).abs(),
            ((v.dp - dp_ref) / dp_ref).abs(),
        );
        let row = DfgRow {
            level,
            ndof: v.ndof,
            h: cfg.mesh.h_cylinder(level),
            cd: v.cd,
            cl: v.cl,
            dp: v.dp,
            err_cd: ecd,
            err_cl: ecl,
            err_dp: edp,
            newton_iters: v.newton_iters,
            factorisations: v.factorisations,
            linear_iterations: (v.linear_iterations > 0)
                .then(|| v.linear_iterations as f64 / v.newton_iters.max(1) as f64),
            wall_s: v.wall_s,
            coarse_levels_s: v.coarse_levels_s,
            assemble_s: v.assemble_s,
            factor_s: v.factor_s,
            solve_s: v.solve_s,
            p_jump_front: v.p_jump[0],
            p_jump_back: v.p_jump[1],
            p_front: v.p_probe[0],
            p_back: v.p_probe[1],
        };
        if cfg.verbose {
            pb.println(format!(
                "dfg-2d1 level {level}: {}",
                serde_json::Value::Object(crate::results::to_row(&row))
            ));
        }
        if ecd <= 1e-4 && ecl <= 1e-3 && edp <= 1e-4 && best.is_none() {
            best = Some((level, v.wall_s));
        }
        result.push_row(&row);
        finest_speed = Some((level, v.speed));
        pb.inc(units(level));
    }
    pb.finish_and_clear();
    // The issue-#3 accuracy targets. They are judged (`*_ceiling`, a failure of the suite)
    // when the run reaches the level the default mesh meets them on, and are informative
    // (`*_target`) for coarser runs such as the unit test's.
    if let Some(last) = result.rows.last().cloned() {
        let judged = judged(&result);
        for (k, target) in TARGETS {
            result
                .summary
                .insert(format!("{k}_finest"), last[k].clone());
            if !judged {
                result.summary.insert(format!("{k}_target"), json!(target));
            }
        }
        // C_D on every level from the target level on, against the tighter bound
        let from_target: Vec<f64> = result
            .rows
            .iter()
            .filter(|r| {
                r["level"]
                    .as_u64()
                    .is_some_and(|l| l as usize >= TARGET_LEVEL)
            })
            .map(|r| r["err_cd"].as_f64().unwrap_or(f64::NAN))
            .collect();
        if !from_target.is_empty() {
            // NaN-propagating maximum: a NaN error must fail, not vanish
            let worst = from_target.iter().copied().fold(f64::NEG_INFINITY, |m, e| {
                if e.is_nan() {
                    e
                } else {
                    m.max(e)
                }
            });
            result.summary.insert(cd_from_target_key(), json!(worst));
        }
    }
    if let Some((level, wall)) = best {
        result
            .summary
            .insert("first_level_meeting_all".into(), json!(level));
        result
            .summary
            .insert("wall_s_first_level_meeting_all".into(), json!(wall));
    }
    let coarse_cells = cfg.mesh.build().map_or(0, |m| m.n_cells());
    result
        .meta
        .insert("mesh".into(), json!(cfg.mesh.to_string()));
    if let Some((level, speed)) = finest_speed {
        let (xr, yr, nx, ny) = SPEED_GRID;
        // 4 significant digits are plenty for a picture and keep the JSON small
        let values: Vec<serde_json::Value> = speed
            .iter()
            .map(|v| {
                if v.is_finite() {
                    json!((v * 1e4).round() / 1e4)
                } else {
                    serde_json::Value::Null
                }
            })
            .collect();
        result.meta.insert(
            "velocity_magnitude".into(),
            json!({"level": level, "x": xr, "y": yr, "nx": nx, "ny": ny, "values": values}),
        );
    }
    result.set_meta(Meta {
        key_columns: vec!["level"],
        error_columns: vec!["err_cd".into(), "err_cl".into(), "err_dp".into()],
        time_columns: vec!["wall_s"],
        h_column: Some("h"),
        expected_slopes: Some(Map::new()),
        title: "DFG benchmark 2D-1 (steady flow around a cylinder, Re = 20)".into(),
        description: format!(
            "Schäfer & Turek (1996) 2D-1 on the coarse quad mesh `{}` ({} cells: an O-grid \
             around the cylinder, `eulerfsi::fem::coarse_meshes::DfgChannelMesh`) refined L times, \
             the cylinder followed exactly (refined boundary nodes on the circle, interior \
             nodes of the curved coarse cells by their transfinite map, isoparametric Q2 at \
             the circle), {} Gauss points per direction. Newton from rest. C_D, C_L from the volume (Babuška–Miller) \
             formulation, Δp = p(0.15,0.2) − p(0.25,0.2). Reference: C_D = {cd_ref}, \
             C_L = {cl_ref}, Δp = {dp_ref} (`references/dfg-2d1.json`). `err_*` are relative \
             errors; `wall_s` is the whole run of the level (mesh to forces), one thread, \
             solver `{solver}`, Newton: {}; h is the size of the cells along the cylinder. \
             `p_jump_front`/`p_jump_back`: the jump of the discontinuous p_h between the two \
             cells that share the probe point (a vertex on the cylinder at every level); Δp \
             uses their average.",
            cfg.mesh,
            coarse_cells,
            cfg.quadrature,
            cfg.jacobian.describe()
        ),
        ..Meta::default()
    });
    result.set_bounds(bounds(&result));
    Ok(result)
}

/// The targets of the finest level, when judged ([`judged`]), and C_D's error from the
/// target level on ([`CD_TOLERANCE_FROM_TARGET_LEVEL`]).
pub fn bounds(result: &SuiteResult) -> Vec<Bound> {
    let mut out = Vec::new();
    if judged(result) {
        for (k, target) in TARGETS {
            out.push(Bound::ceiling(format!("{k}_finest"), json!(target)));
        }
    }
    if result.summary.contains_key(&cd_from_target_key()) {
        out.push(Bound::ceiling(
            cd_from_target_key(),
            json!(CD_TOLERANCE_FROM_TARGET_LEVEL),
        ));
    }
    out
}

/// The |u| picture of the finest level from `meta.velocity_magnitude = {level, x: [x0, x1],
/// y: [y0, y1], nx, ny, values: [row-major, y outer]}`, the cylinder (centre (0.2, 0.2),
/// D = 0.1, Schäfer & Turek 1996) drawn as its circle.
pub fn velocity_magnitude_svg(result: &SuiteResult) -> Option<String> {
    let v = result.meta.get("velocity_magnitude")?;
    let (nx, ny) = (v["nx"].as_u64()? as usize, v["ny"].as_u64()? as usize);
    let map = heat_map::HeatMap {
        name: "|u_h|",
        caption: format!(
            "|u_h| around the cylinder (level {}, sampled on {nx} × {ny} points)",
            v["level"].as_u64().unwrap_or(0)
        ),
        x_label: "x",
        y_label: "y",
        circles: vec![([0.2, 0.2], 0.05)],
    };
    heat_map::magnitude_svg(
        &map,
        &f64_array(&v["x"]),
        &f64_array(&v["y"]),
        (nx, ny),
        &f64_array(&v["values"]),
    )
}

/// Suite `dfg-2d1`.
pub struct Dfg2d1;

impl Suite for Dfg2d1 {
    fn name(&self) -> &'static str {
        "dfg-2d1"
    }
    fn description(&self) -> &'static str {
        "DFG benchmark 2D-1 (steady, Re = 20): C_D, C_L, Δp against the Schäfer–Turek reference"
    }
    /// Nightly: levels 1 to 4 (capped by the plan's finest MMS level); quick: 1 to 3, the
    /// level the accuracy targets are judged from.
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let finest = if plan.is_quick() { TARGET_LEVEL } else { 4 };
        vec![SuiteOptions::on(
            Levels {
                first: 1,
                last: plan.max_level.min(finest),
            },
            plan,
        )]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        let levels = o.levels.unwrap_or(Levels { first: 1, last: 3 });
        let cfg = Dfg1Config {
            solver: o.solver.clone(),
            jacobian: o.jacobian_update(Dfg1Config::default_jacobian(&o.solver)),
            quadrature: o.quadrature,
            verbose: o.verbose,
            mesh: o.dfg_mesh.clone().unwrap_or_default(),
            nested: o.nested,
        };
        run(levels, &cfg)
    }
    fn bounds(&self, r: &SuiteResult) -> Vec<Bound> {
        bounds(r)
    }
    fn plots(&self, r: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
        let mut out = crate::plots::loglog::convergence_plots(r, dir, stem)?;
        save(
            dir,
            format!("{stem}-velocity.svg"),
            velocity_magnitude_svg(r),
            format!("{}: velocity magnitude around the cylinder", r.title()),
            &mut out,
        )?;
        Ok(out)
    }
}
