//! Suite `area-table`: the cylinder-shear reversibility test (thesis §4.1, SPEC §4) against
//! the thesis' Table 4.1, per formulation, level and time step.
//!
//! Every run goes to T = 12 with Crank–Nicolson (Δt = 0.1 in the thesis; `dts` adds others).
//! The solid area is ∫ H(−φ) on the Q2 level set with sub-cell integration
//! (`eulerfsi::solid::interface::solid_moments`), against the exact π·0.5². The shape measures
//! (Taylor D, largest deviation of the interface radius from 0.5) come from the extracted
//! interface polyline. The thesis' areas came from ParaView's "Integrate Variables", which
//! explains most of its error at t = 0 (SPEC §4); we show both side by side.
//!
//! With several time steps, each formulation and level gets the observed order in Δt and
//! the Δt → 0 value (Richardson from the two smallest steps, CN being second order) of
//! Taylor D(2), A(12) and max|r − 0.5|(12): the model must not change with Δt.

use std::time::Instant;

use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::solid::fluid_solid::FluidSolidState;
use eulerfsi::solid::interface::{solid_shape, Polyline};
use eulerfsi::solid::level_set::Stabilisation;
use serde::Serialize;
use serde_json::{json, Value};

use super::suite::{ElasticOptions, ReportPlan, Suite, SuiteOptions};
use crate::common::{make_solver, reference, HarnessError, Levels};
use crate::convergence::{observed_order_dt, richardson_dt0};
use crate::plots::PlotFile;
use crate::progress::Progress;
use crate::results::{to_row, Bound, Meta, Row, SuiteResult};
use crate::setups::cylinder_shear::{CylinderShear, CylinderShearConfig};
use crate::setups::formulation::DEFAULT_RELAX_TIME;

pub mod render;

pub use crate::plots::interfaces::polylines_json;
pub use crate::scene::run::INTERFACE_SUBDIVISIONS;

/// Interfaces are kept at these times (t = 0, maximum stretch, recovered).
pub const SNAPSHOT_TIMES: [f64; 3] = [0.0, 2.0, 12.0];

/// The thesis' time step, the one Table 4.1 is judged at.
pub const THESIS_DT: f64 = 0.1;

/// One sample of the time series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeSample {
    pub t: f64,
    pub area: f64,
    pub centroid: [f64; 2],
    /// Taylor deformation of the interface (NaN when the interface is not one closed curve).
    pub taylor_d: f64,
    /// max | |x − centroid| − 0.5 | on the interface.
    pub radius_deviation: f64,
    /// The smallest eigenvalue of B over the Q2 nodes (< 0: B is not positive semi-definite).
    pub b_min_eig: f64,
    pub newton_iterations: usize,
}

/// A whole run of the scene.
pub struct ShearRun {
    pub level: usize,
    pub formulation: String,
    pub dt: f64,
    pub ndof: usize,
    pub nel: usize,
    pub h: f64,
    pub samples: Vec<ShapeSample>,
    /// (t, polylines) at the snapshot times reached.
    pub interfaces: Vec<(f64, Vec<Polyline>)>,
    pub wall_s: f64,
    pub steps: usize,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    pub level_set_s: f64,
    /// Jacobians assembled and factored over the run.
    pub factorisations: usize,
    /// Sub-steps at which the inflow nodes of B changed.
    pub inflow_changes: usize,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
}

/// The shape of the solid in `state` (on its mesh, [`solid_shape`]) and the smallest
/// eigenvalue of B.
pub fn shape_sample(
    state: &FluidSolidState,
    radius: f64,
    newton_iterations: usize,
) -> (ShapeSample, Vec<Polyline>) {
    let (shape, lines) = solid_shape(
        state.mesh(),
        state.dofs(),
        state.phi(),
        radius,
        INTERFACE_SUBDIVISIONS,
    );
    (
        ShapeSample {
            t: state.base.t,
            area: shape.area,
            centroid: shape.centroid,
            taylor_d: shape.taylor_d,
            radius_deviation: shape.radius_deviation,
            b_min_eig: state.b_min_eigenvalue(),
            newton_iterations,
        },
        lines,
    )
}

/// Runs the scene to `cfg.t_end`, sampling the shape after every step.
pub fn run_shear(
    cfg: &CylinderShearConfig,
    progress: Option<&Progress>,
) -> Result<ShearRun, HarnessError> {
    let started = Instant::now();
    let scene = CylinderShear::new(cfg)?;
    let problem = scene.problem();
    let mut state = problem.start(&scene.mesh, 0.0)?;
    let mut solver = make_solver(&cfg.solver, state.dofs())?;
    let (first, lines) = shape_sample(&state, cfg.radius, 0);
    let mut run = ShearRun {
        level: cfg.level,
        formulation: cfg.formulation.clone(),
        dt: cfg.dt,
        ndof: state.n_model_dofs(),
        nel: state.dofs().n_cells,
        h: scene.h,
        samples: vec![first],
        interfaces: vec![(0.0, lines)],
        wall_s: 0.0,
        steps: 0,
        assemble_s: 0.0,
        factor_s: 0.0,
        solve_s: 0.0,
        level_set_s: 0.0,
        factorisations: 0,
        inflow_changes: 0,
        failure: None,
    };
    let n_steps = (cfg.t_end / cfg.dt).round() as usize;
    for step in 0..n_steps {
        let reports = match scene.step(&problem, &mut state, solver.as_mut()) {
            Ok(r) => r,
            Err(e) => {
                run.failure = Some(format!("step {} (t = {:.2}): {e}", step + 1, state.base.t));
                break;
            }
        };
        let iterations = reports.iter().map(|r| r.iterations).sum();
        let (sample, lines) = shape_sample(&state, cfg.radius, iterations);
        if !sample.area.is_finite() {
            run.failure = Some(format!("step {}: the area is not finite", step + 1));
            break;
        }
        if SNAPSHOT_TIMES
            .iter()
            .any(|&ts| ts > 0.0 && (state.base.t - ts).abs() < 0.5 * cfg.dt)
        {
            run.interfaces.push((state.base.t, lines));
        }
        run.samples.push(sample);
        if let Some(pb) = progress {
            pb.set_message(format!(
                "{} L{} Δt = {} t = {:.2}, area err {:.3} %, Newton {iterations}",
                cfg.formulation,
                cfg.level,
                cfg.dt,
                state.base.t,
                100.0 * area_error(sample.area).abs()
            ));
            pb.inc(step_units(cfg.level));
        }
    }
    let stats = state.base.stats;
    run.steps = state.base.steps;
    run.assemble_s = stats.assemble_s;
    run.factor_s = stats.factor_s;
    run.solve_s = stats.solve_s;
    run.level_set_s = state.level_set_s;
    run.factorisations = stats.factorisations;
    run.inflow_changes = state.inflow_changes;
    run.wall_s = started.elapsed().as_secs_f64();
    Ok(run)
}

/// Work units of one time step at `level` for the progress estimate: the cost of a step
/// grows with the cells.
pub fn step_units(level: usize) -> u64 {
    1 << (2 * level)
}

/// (A − πr²)/πr² for the disk r = 0.5.
pub fn area_error(area: f64) -> f64 {
    let exact = std::f64::consts::PI * 0.25;
    (area - exact) / exact
}

/// The sample at time `t` (within half the smallest step the suites use).
pub fn at_time(samples: &[ShapeSample], t: f64) -> Option<&ShapeSample> {
    samples
        .iter()
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
        .filter(|s| (s.t - t).abs() < 1e-6)
}

pub struct AreaTableConfig {
    pub levels: Levels,
    pub formulations: Vec<String>,
    /// Time steps; each formulation and level is run with each.
    pub dts: Vec<f64>,
    /// The model and solver settings of every run (its level, formulation and dt are set
    /// per run): end time, relaxation, stress form, B stabilisation, viscous form, solver.
    pub model: CylinderShearConfig,
}

impl Default for AreaTableConfig {
    fn default() -> Self {
        Self {
            levels: Levels { first: 3, last: 6 },
            formulations: vec!["thesis".into(), "blended".into()],
            dts: vec![THESIS_DT],
            model: CylinderShearConfig::default(),
        }
    }
}

/// The model choices of `cfg` that differ from the defaults, as a short label
/// (`viscous=gradient`, `b=supg(1)`, `stress=full`, `relax=none`); empty for the defaults.
pub fn variant_label(cfg: &CylinderShearConfig) -> String {
    let d = CylinderShearConfig::default();
    let mut parts = Vec::new();
    if cfg.scheme != d.scheme {
        parts.push(format!("scheme={}", cfg.scheme.name()));
    }
    if cfg.rannacher != d.rannacher {
        parts.push(format!("rannacher={}", cfg.rannacher));
    }
    if cfg.stress_form != d.stress_form {
        parts.push("stress=full".to_string());
    }
    if cfg.viscous != d.viscous {
        parts.push(match cfg.viscous {
            ViscousForm::Gradient => "viscous=gradient".to_string(),
            ViscousForm::Symmetric => "viscous=symmetric".to_string(),
        });
    }
    match cfg.b_stabilisation {
        Stabilisation::Galerkin => {}
        Stabilisation::Supg { delta } => parts.push(format!("b=supg({delta})")),
        Stabilisation::StreamlineDiffusion { delta } => parts.push(format!("b=sd({delta})")),
    }
    if cfg.formulation == "blended" && cfg.relax_time != DEFAULT_RELAX_TIME {
        parts.push(match cfg.relax_time {
            None => "relax=none".to_string(),
            Some(t) => format!("relax={t}"),
        });
    }
    parts.join(",")
}

/// One row of the table: a run of one formulation, level and time step.
#[derive(Debug, Clone, Serialize)]
pub struct AreaRow {
    pub formulation: String,
    pub level: usize,
    pub dt: f64,
    /// Model choices that differ from the defaults ([`variant_label`]); empty for defaults.
    pub variant: String,
    pub h: f64,
    pub ndof: usize,
    pub nel: usize,
    pub area_t0: f64,
    pub err_t0_pct: f64,
    pub area_t2: f64,
    pub err_t2_pct: f64,
    pub area_t12: f64,
    pub err_t12_pct: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thesis_area_t0: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thesis_err_t0_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thesis_area_t2: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thesis_err_t2_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thesis_area_t12: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thesis_err_t12_pct: Option<f64>,
    pub taylor_d_t2: f64,
    pub radius_dev_t12: f64,
    pub radius_dev_t12_over_h: f64,
    /// The smallest eigenvalue of B over the nodes and the whole run.
    pub b_min_eig: f64,
    pub steps: usize,
    pub newton_per_step: f64,
    pub wall_s: f64,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    pub level_set_s: f64,
    pub factorisations: usize,
    /// Sub-steps at which B's inflow nodes changed (each drops the kept factorisation).
    pub inflow_changes: usize,
    pub failure: String,
}

impl AreaRow {
    fn new(run: &ShearRun, variant: String, thesis: Option<&Value>) -> Self {
        let value =
            |t: f64, f: fn(&ShapeSample) -> f64| at_time(&run.samples, t).map_or(f64::NAN, f);
        let area = |t: f64| value(t, |s| s.area);
        let err = |t: f64| 100.0 * area_error(area(t)).abs();
        let th = |key: &str| thesis.and_then(|th| th[key].as_f64());
        let dev = value(12.0, |s| s.radius_deviation);
        let newton: usize = run.samples.iter().map(|s| s.newton_iterations).sum();
        Self {
            formulation: run.formulation.clone(),
            level: run.level,
            dt: run.dt,
            variant,
            h: run.h,
            ndof: run.ndof,
            nel: run.nel,
            area_t0: area(0.0),
            err_t0_pct: err(0.0),
            area_t2: area(2.0),
            err_t2_pct: err(2.0),
            area_t12: area(12.0),
            err_t12_pct: err(12.0),
            thesis_area_t0: th("area_t0"),
            thesis_err_t0_pct: th("err_t0_pct"),
            thesis_area_t2: th("area_t2"),
            thesis_err_t2_pct: th("err_t2_pct"),
            thesis_area_t12: th("area_t12"),
            thesis_err_t12_pct: th("err_t12_pct"),
            taylor_d_t2: value(2.0, |s| s.taylor_d),
            radius_dev_t12: dev,
            radius_dev_t12_over_h: dev / run.h,
            b_min_eig: run
                .samples
                .iter()
                .map(|s| s.b_min_eig)
                .fold(f64::INFINITY, f64::min),
            steps: run.steps,
            newton_per_step: newton as f64 / run.steps.max(1) as f64,
            wall_s: run.wall_s,
            assemble_s: run.assemble_s,
            factor_s: run.factor_s,
            solve_s: run.solve_s,
            level_set_s: run.level_set_s,
            factorisations: run.factorisations,
            inflow_changes: run.inflow_changes,
            failure: run.failure.clone().unwrap_or_default(),
        }
    }
}

/// The key of a run's series and interfaces: `thesis-L3` for the thesis' Δt and the default
/// model, with `-dt0.05` and `-<variant>` appended otherwise.
pub fn run_key(formulation: &str, level: usize, dt: f64, variant: &str) -> String {
    let mut key = format!("{formulation}-L{level}");
    if dt != THESIS_DT {
        key.push_str(&format!("-dt{dt}"));
    }
    if !variant.is_empty() {
        key.push('-');
        key.push_str(variant);
    }
    key
}

pub fn run(cfg: &AreaTableConfig) -> Result<SuiteResult, HarnessError> {
    let thesis = reference("thesis.json")?;
    let thesis_level = |level: usize| {
        thesis["levels"]
            .as_array()
            .and_then(|a| a.iter().find(|r| r["level"].as_u64() == Some(level as u64)))
            .cloned()
    };
    let mut dts = cfg.dts.clone();
    dts.sort_by(|a, b| b.total_cmp(a));
    dts.dedup();
    if dts.is_empty() || dts.iter().any(|dt| !(*dt > 0.0 && dt.is_finite())) {
        return Err(HarnessError::Other(format!(
            "area-table: the time steps must be positive, got {dts:?}"
        )));
    }
    let mut result = SuiteResult::new("area-table");
    let steps: u64 = dts
        .iter()
        .map(|dt| (cfg.model.t_end / dt).round() as u64)
        .sum();
    let total: u64 =
        cfg.formulations.len() as u64 * cfg.levels.iter().map(step_units).sum::<u64>() * steps;
    let pb = Progress::new("area-table", total);
    let mut series = serde_json::Map::new();
    let mut interfaces = serde_json::Map::new();
    for formulation in &cfg.formulations {
        for level in cfg.levels.iter() {
            for &dt in &dts {
                let shear = CylinderShearConfig {
                    level,
                    formulation: formulation.clone(),
                    dt,
                    ..cfg.model.clone()
                };
                let variant = variant_label(&shear);
                let run = run_shear(&shear, Some(&pb))?;
                let key = run_key(formulation, level, dt, &variant);
                let row = to_row(&AreaRow::new(&run, variant, thesis_level(level).as_ref()));
                if cfg.model.verbose {
                    pb.println(format!("area-table {key}: {}", Value::Object(row.clone())));
                }
                result.rows.push(row);
                series.insert(
                    key.clone(),
                    Value::Array(
                        run.samples
                            .iter()
                            .map(|s| {
                                json!([
                                    s.t,
                                    s.area,
                                    100.0 * area_error(s.area),
                                    s.centroid[0],
                                    s.centroid[1],
                                    s.taylor_d,
                                    s.radius_deviation,
                                    s.newton_iterations,
                                    s.b_min_eig
                                ])
                            })
                            .collect(),
                    ),
                );
                let mut snaps = serde_json::Map::new();
                for (t, lines) in &run.interfaces {
                    snaps.insert(format!("{t:.1}"), polylines_json(lines));
                }
                interfaces.insert(key, Value::Object(snaps));
            }
        }
    }
    pb.finish_and_clear();
    summarise(&mut result);
    let m = &mut result.meta;
    m.insert(
        "series_columns".into(),
        json!([
            "t",
            "area",
            "area_err_pct",
            "cx",
            "cy",
            "taylor_d",
            "radius_dev",
            "newton",
            "b_min_eig"
        ]),
    );
    m.insert("series".into(), Value::Object(series));
    m.insert("interfaces".into(), Value::Object(interfaces));
    let relax = match cfg.model.relax_time {
        Some(t) => {
            format!("B relaxed to I with τ_r = {t} where φ > ε (ramped in from φ = ε to 4ε)")
        }
        None => "B not relaxed in the fluid".to_string(),
    };
    result.set_meta(Meta {
        key_columns: vec!["formulation", "level", "dt", "variant"],
        error_columns: vec![
            "err_t0_pct".into(),
            "err_t2_pct".into(),
            "err_t12_pct".into(),
        ],
        time_columns: vec!["wall_s", "assemble_s", "factor_s", "solve_s", "level_set_s"],
        h_column: Some("h"),
        group_column: Some("formulation"),
        expected_slopes: Some(serde_json::Map::new()),
        title: "Cylinder shear: solid area against thesis Table 4.1".into(),
        description: format!(
            "Thesis §4.1 / SPEC §4: [−1,1]², disk r = 0.5, ν = 1, G = 4, walls ±0.5 for \
             t ≤ 2 then at rest, do-nothing left/right (symmetric viscous form: σn = 0 \
             there), Crank–Nicolson Δt = {dts:?} to T = {}. Formulations `thesis` (B = I in \
             the solid, 0 in the fluid, φ passive) and `blended` (H_ε(φ)G(B − I), ε = 1.5h, φ \
             coupled, {relax}). Both carry the isotropic part of the solid stress in the \
             pressure (deviatoric stress), so a disk at rest is an exact discrete equilibrium \
             (suite `rest-state`); B and φ take boundary data at inflow nodes only. Area = \
             ∫H(−φ) by sub-cell integration of the Q2 level set; `err_*_pct` = |A − π/4|/(π/4) \
             in %; `thesis_*` are Table 4.1 (areas from ParaView, `references/thesis.json`). \
             `taylor_d_t2`: Taylor deformation at maximum stretch; `radius_dev_t12`: largest \
             deviation of the interface radius from 0.5 at the end (recovered when < 2h); \
             `b_min_eig`: the smallest eigenvalue of B over the nodes and the run. `variant` \
             names model choices other than the defaults. With several Δt the summary has per \
             formulation and level the observed order in Δt and the Δt → 0 value (Richardson) \
             of Taylor D(2), A(12) and max|r − 0.5|(12). Linear solver `{}`; the times are \
             the whole run.",
            cfg.model.t_end, cfg.model.solver
        ),
        ..Meta::default()
    });
    result.set_bounds(bounds(&result));
    Ok(result)
}

/// Whether a row is one of Table 4.1's: the thesis' Δt and the default model.
fn is_table_row(row: &Row) -> bool {
    row["dt"].as_f64() == Some(THESIS_DT) && row["variant"].as_str().is_none_or(str::is_empty)
}

/// The formulations of the rows, in order of first appearance.
fn formulations(result: &SuiteResult) -> Vec<String> {
    let mut formulations: Vec<String> = Vec::new();
    for row in &result.rows {
        if let Some(f) = row["formulation"].as_str() {
            if !formulations.iter().any(|g| g == f) {
                formulations.push(f.to_string());
            }
        }
    }
    formulations
}

/// The formulations with rows of Table 4.1 ([`is_table_row`]): those judged against it.
fn judged_formulations(result: &SuiteResult) -> Vec<String> {
    formulations(result)
        .into_iter()
        .filter(|f| {
            result
                .rows
                .iter()
                .any(|r| r["formulation"].as_str() == Some(f) && is_table_row(r))
        })
        .collect()
}

/// The largest radius deviation at t = 12, in cells.
pub const RADIUS_DEVIATION_CEILING: f64 = 0.1;

/// The floor of the observed order in Δt of Taylor D(2) (Crank–Nicolson is second order).
pub const ORDER_DT_FLOOR: f64 = 1.8;

/// The summary from the rows. On Table 4.1's rows ([`is_table_row`]), per formulation:
/// whether its area error is below the thesis' at every level and time (`below_thesis_*`),
/// at least ten times below (`tenfold_below_thesis_*`, the goal: every formulation), and the
/// largest radius deviation at t = 12 in cells. Per formulation and level with three or
/// more time steps (default model): the observed order in Δt and the Δt → 0 values of
/// Taylor D(2), A(12) and max|r − 0.5|(12), and at the finest such level
/// `order_dt_taylor_d_<formulation>`. The bounds are [`bounds`].
pub fn summarise(result: &mut SuiteResult) {
    let formulations = formulations(result);
    let ran = |row: &Row| row["failure"].as_str().is_none_or(str::is_empty);
    let below = |row: &Row, factor: f64| {
        ran(row)
            && ["t0", "t2", "t12"].iter().all(|t| {
                let ours = row[&format!("err_{t}_pct")].as_f64();
                let thesis = row[&format!("thesis_err_{t}_pct")].as_f64();
                matches!((ours, thesis), (Some(o), Some(th)) if factor * o < th)
            })
    };
    let summary = &mut result.summary;
    let (mut n_below, mut n_tenfold, mut n_judged) = (0, 0, 0usize);
    for f in &formulations {
        let rows: Vec<&Row> = result
            .rows
            .iter()
            .filter(|r| r["formulation"].as_str() == Some(f) && is_table_row(r))
            .collect();
        if rows.is_empty() {
            continue;
        }
        n_judged += 1;
        let ok = rows.iter().all(|r| below(r, 1.0));
        let tenfold = rows.iter().all(|r| below(r, 10.0));
        n_below += ok as usize;
        n_tenfold += tenfold as usize;
        summary.insert(format!("below_thesis_{f}"), json!(ok as u8));
        summary.insert(format!("tenfold_below_thesis_{f}"), json!(tenfold as u8));
        let dev = rows
            .iter()
            .map(|r| r["radius_dev_t12_over_h"].as_f64().unwrap_or(f64::NAN))
            .fold(f64::NEG_INFINITY, |m, v| {
                if v.is_nan() {
                    f64::NAN
                } else {
                    m.max(v)
                }
            });
        if rows.iter().any(|r| r["area_t12"].as_f64().is_some()) {
            summary.insert(format!("radius_dev_t12_over_h_max_{f}"), json!(dev));
        }
    }
    if n_judged > 0 {
        summary.insert("formulations_below_thesis".into(), json!(n_below));
        summary.insert("formulations_tenfold_below_thesis".into(), json!(n_tenfold));
    }
    // convergence in Δt: per formulation and level, from the default model's rows
    for f in &formulations {
        let mut finest_order = None;
        let mut levels: Vec<u64> = result
            .rows
            .iter()
            .filter(|r| r["formulation"].as_str() == Some(f))
            .filter_map(|r| r["level"].as_u64())
            .collect();
        levels.sort_unstable();
        levels.dedup();
        for level in levels {
            let mut rows: Vec<&Row> = result
                .rows
                .iter()
                .filter(|r| {
                    r["formulation"].as_str() == Some(f)
                        && r["level"].as_u64() == Some(level)
                        && r["variant"].as_str().is_none_or(str::is_empty)
                        && ran(r)
                })
                .collect();
            let dt_of = |r: &Row| r["dt"].as_f64().unwrap_or(f64::NAN);
            rows.sort_by(|a, b| dt_of(b).total_cmp(&dt_of(a)));
            let n = rows.len();
            if n < 3 {
                continue;
            }
            let dt = |i: usize| rows[i]["dt"].as_f64().unwrap_or(f64::NAN);
            for (col, name) in [
                ("taylor_d_t2", "taylor_d"),
                ("area_t12", "area_t12"),
                ("radius_dev_t12", "radius_dev_t12"),
            ] {
                let v = |i: usize| rows[i][col].as_f64().unwrap_or(f64::NAN);
                let order = observed_order_dt([
                    (dt(n - 3), v(n - 3)),
                    (dt(n - 2), v(n - 2)),
                    (dt(n - 1), v(n - 1)),
                ]);
                let dt0 = richardson_dt0(v(n - 2), v(n - 1), dt(n - 2) / dt(n - 1));
                summary.insert(
                    format!("order_dt_{name}_{f}_L{level}"),
                    json!(order.unwrap_or(f64::NAN)),
                );
                summary.insert(format!("{col}_dt0_{f}_L{level}"), json!(dt0));
                if name == "taylor_d" {
                    finest_order = Some(order.unwrap_or(f64::NAN));
                }
            }
        }
        if let Some(order) = finest_order {
            summary.insert(format!("order_dt_taylor_d_{f}"), json!(order));
        }
    }
}

/// Per judged formulation the ceiling on its radius deviation; at least one formulation
/// below the thesis everywhere, every one ten times below; the order in Δt of Taylor D(2)
/// where there is one.
pub fn bounds(result: &SuiteResult) -> Vec<Bound> {
    let mut out = Vec::new();
    let judged = judged_formulations(result);
    for f in &judged {
        let key = format!("radius_dev_t12_over_h_max_{f}");
        if result.summary.contains_key(&key) {
            out.push(Bound::ceiling(key, json!(RADIUS_DEVIATION_CEILING)));
        }
    }
    if !judged.is_empty() {
        out.push(Bound::floor("formulations_below_thesis", json!(1)));
        out.push(Bound::floor(
            "formulations_tenfold_below_thesis",
            json!(judged.len()),
        ));
    }
    for f in formulations(result) {
        let key = format!("order_dt_taylor_d_{f}");
        if result.summary.contains_key(&key) {
            out.push(Bound::floor(key, json!(ORDER_DT_FLOOR)));
        }
    }
    out
}

/// Adds the rows, series and interfaces of `other` (the same suite run on other levels,
/// time steps or model variants, e.g. the level-6 runs done separately) to `result`, rows
/// ordered by formulation, variant, level and decreasing Δt, and recomputes the summary and
/// its bounds.
pub fn merge(result: &mut SuiteResult, other: &SuiteResult) {
    let key = |r: &Row| {
        (
            r["formulation"].as_str().unwrap_or("").to_string(),
            r["variant"].as_str().unwrap_or("").to_string(),
            r["level"].as_u64().unwrap_or(0),
            // larger steps first
            std::cmp::Reverse(r["dt"].as_f64().map_or(0, |dt| (dt * 1e9).round() as u64)),
        )
    };
    for row in &other.rows {
        result.rows.retain(|r| key(r) != key(row));
        result.rows.push(row.clone());
    }
    result.rows.sort_by_key(key);
    for key in ["series", "interfaces"] {
        if let Some(Value::Object(theirs)) = other.meta.get(key) {
            let entry = result
                .meta
                .entry(key.to_string())
                .or_insert_with(|| Value::Object(serde_json::Map::new()));
            if let Value::Object(ours) = entry {
                for (k, v) in theirs {
                    ours.insert(k.clone(), v.clone());
                }
            }
        }
    }
    summarise(result);
    result.set_bounds(bounds(result));
}

/// The time steps of the Δt study beside the thesis' (Δt/2, Δt/4, Δt/8).
pub const STUDY_DTS: [f64; 3] = [0.05, 0.025, 0.0125];

/// The model variants of the report: every term with a choice (SPEC §1), one at a time.
pub fn report_variants() -> Vec<ElasticOptions> {
    vec![
        ElasticOptions {
            viscous: Some(ViscousForm::Gradient),
            ..Default::default()
        },
        ElasticOptions {
            b_stabilisation: Some(Stabilisation::Supg { delta: 1.0 }),
            ..Default::default()
        },
        ElasticOptions {
            b_stabilisation: Some(Stabilisation::StreamlineDiffusion { delta: 1.0 }),
            ..Default::default()
        },
    ]
}

/// Suite `area-table`.
pub struct AreaTable;

impl Suite for AreaTable {
    fn name(&self) -> &'static str {
        "area-table"
    }
    fn description(&self) -> &'static str {
        "cylinder shear against thesis Table 4.1: area, stretch and recovery per formulation, level, Δt"
    }
    /// Table 4.1 from level 3 to the plan's finest area level (nightly 6, quick 3); then the
    /// Δt study ([`STUDY_DTS`]) and the model variants ([`report_variants`]) on levels 3–4
    /// (nightly) or 3 (quick), merged into one table.
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let table = Levels {
            first: 3,
            last: plan.area_max_level.max(3),
        };
        let study = Levels {
            first: 3,
            last: if plan.is_quick() {
                3
            } else {
                table.last.min(4)
            },
        };
        let mut runs = vec![SuiteOptions::on(table, plan)];
        if !plan.is_quick() {
            runs.push(SuiteOptions {
                dts: STUDY_DTS.to_vec(),
                ..SuiteOptions::on(study, plan)
            });
        }
        for v in report_variants() {
            runs.push(SuiteOptions {
                elastic: v,
                ..SuiteOptions::on(study, plan)
            });
        }
        runs
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        let defaults = AreaTableConfig::default();
        run(&AreaTableConfig {
            levels: o.levels.unwrap_or(Levels { first: 3, last: 5 }),
            formulations: if o.formulations.is_empty() {
                defaults.formulations
            } else {
                o.formulations.clone()
            },
            dts: if o.dts.is_empty() {
                defaults.dts
            } else {
                o.dts.clone()
            },
            model: o.elastic_model(),
        })
    }
    fn bounds(&self, r: &SuiteResult) -> Vec<Bound> {
        bounds(r)
    }
    fn merge(&self, into: &mut SuiteResult, other: &SuiteResult) -> bool {
        merge(into, other);
        true
    }
    fn markdown(&self, r: &SuiteResult) -> Option<String> {
        Some(render::area_table_markdown(r))
    }
    fn plots(
        &self,
        r: &SuiteResult,
        dir: &std::path::Path,
        stem: &str,
    ) -> std::io::Result<Vec<PlotFile>> {
        let mut out = crate::plots::loglog::convergence_plots(r, dir, stem)?;
        out.extend(render::figures(r, dir, stem)?);
        Ok(out)
    }
}
