//! Suite `area-table` (issue #4): the cylinder-shear reversibility test (thesis §4.1,
//! SPEC §4) against the thesis' Table 4.1, level by level and for each formulation.
//!
//! Every run goes to T = 12 with Crank–Nicolson, Δt = 0.1. The solid area is ∫ H(−φ) on the
//! Q2 level set with sub-cell integration (`eulerfsi::interface::solid_moments`), against
//! the exact π·0.5². The shape measures (Taylor D, largest deviation of the interface radius
//! from 0.5) come from the extracted interface polyline. The thesis' areas came from
//! ParaView's "Integrate Variables", which explains most of its error at t = 0 (SPEC §4); we
//! show both side by side.

use std::time::Instant;

use eulerfsi::fluid_solid::FluidSolidState;
use eulerfsi::interface::{
    interface_polylines, shape_measures, solid_moments, AreaQuadrature, Polyline,
};
use serde_json::{json, Value};

use super::cylinder_shear::{CylinderShear, CylinderShearConfig};
use super::{make_solver, reference, HarnessError, Levels};
use crate::results::{Row, SuiteResult};

/// Sub-grid of a cut cell for the interface polylines.
const INTERFACE_SUBDIVISIONS: usize = 4;

/// Interfaces are kept at these times (t = 0, maximum stretch, recovered).
pub const SNAPSHOT_TIMES: [f64; 3] = [0.0, 2.0, 12.0];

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
    pub newton_iterations: usize,
}

/// A whole run of the scene.
pub struct ShearRun {
    pub level: usize,
    pub formulation: String,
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
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
}

/// The shape of the solid in `state` (on its mesh): area and centroid of φ < 0, and the
/// Taylor D and radius deviation from `radius` of the longest closed interface curve.
pub fn shape_sample(
    state: &FluidSolidState,
    radius: f64,
    newton_iterations: usize,
) -> (ShapeSample, Vec<Polyline>) {
    let phi = state.phi();
    let dofs = state.dofs();
    let m = solid_moments(&state.mesh, dofs, phi, AreaQuadrature::default());
    let lines = interface_polylines(&state.mesh, dofs, phi, INTERFACE_SUBDIVISIONS);
    // the longest closed curve is the disk's interface
    let shape = lines
        .iter()
        .filter(|l| l.closed)
        .max_by(|a, b| a.length().total_cmp(&b.length()))
        .and_then(|l| shape_measures(l, radius));
    (
        ShapeSample {
            t: state.t,
            area: m.area,
            centroid: m.centroid,
            taylor_d: shape.map_or(f64::NAN, |s| s.taylor_d),
            radius_deviation: shape.map_or(f64::NAN, |s| s.max_radius_deviation),
            newton_iterations,
        },
        lines,
    )
}

/// Runs the scene to `cfg.t_end`, sampling the shape after every step.
pub fn run_shear(
    cfg: &CylinderShearConfig,
    progress: Option<&indicatif::ProgressBar>,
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
        failure: None,
    };
    let n_steps = (cfg.t_end / cfg.dt).round() as usize;
    for step in 0..n_steps {
        let reports = match scene.step(&problem, &mut state, solver.as_mut()) {
            Ok(r) => r,
            Err(e) => {
                run.failure = Some(format!("step {} (t = {:.2}): {e}", step + 1, state.t));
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
            .any(|&ts| ts > 0.0 && (state.t - ts).abs() < 0.5 * cfg.dt)
        {
            run.interfaces.push((state.t, lines));
        }
        run.samples.push(sample);
        if let Some(pb) = progress {
            pb.set_message(format!(
                "{} L{} t = {:.1}, area err {:.3} %, Newton {iterations}",
                cfg.formulation,
                cfg.level,
                state.t,
                100.0 * area_error(sample.area).abs()
            ));
            pb.inc(1);
        }
    }
    run.steps = state.steps;
    run.assemble_s = state.assemble_s;
    run.factor_s = state.factor_s;
    run.solve_s = state.solve_s;
    run.level_set_s = state.level_set_s;
    run.factorisations = state.factorisations;
    run.wall_s = started.elapsed().as_secs_f64();
    Ok(run)
}

/// (A − πr²)/πr² for the disk r = 0.5.
pub fn area_error(area: f64) -> f64 {
    let exact = std::f64::consts::PI * 0.25;
    (area - exact) / exact
}

/// The sample closest to time `t`.
fn at_time(samples: &[ShapeSample], t: f64) -> Option<&ShapeSample> {
    samples
        .iter()
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
        .filter(|s| (s.t - t).abs() < 1e-6 + 0.05)
}

pub struct AreaTableConfig {
    pub levels: Levels,
    pub formulations: Vec<String>,
    pub t_end: f64,
    pub solver: String,
    /// Newton's Jacobian-reuse contraction factor (0: exact Newton).
    pub jacobian_reuse: f64,
    pub verbose: bool,
}

impl Default for AreaTableConfig {
    fn default() -> Self {
        Self {
            levels: Levels { first: 3, last: 6 },
            formulations: vec!["thesis".into(), "blended".into()],
            t_end: 12.0,
            solver: "faer+sc".into(),
            jacobian_reuse: CylinderShearConfig::default().jacobian_reuse,
            verbose: false,
        }
    }
}

fn polylines_json(lines: &[Polyline]) -> Value {
    Value::Array(
        lines
            .iter()
            .map(|l| {
                json!({
                    "closed": l.closed,
                    "points": l.points.iter().map(|p| json!([p[0], p[1]])).collect::<Vec<_>>(),
                })
            })
            .collect(),
    )
}

pub fn run(cfg: &AreaTableConfig) -> Result<SuiteResult, HarnessError> {
    let thesis = reference("thesis.json")?;
    let thesis_level = |level: usize| {
        thesis["levels"]
            .as_array()
            .and_then(|a| a.iter().find(|r| r["level"].as_u64() == Some(level as u64)))
            .cloned()
    };
    let mut result = SuiteResult::new("area-table");
    let total_steps: usize = cfg.levels.iter().count()
        * cfg.formulations.len()
        * (cfg.t_end / CylinderShearConfig::default().dt).round() as usize;
    let pb = super::progress(total_steps, "area-table");
    let mut series = serde_json::Map::new();
    let mut interfaces = serde_json::Map::new();
    for formulation in &cfg.formulations {
        for level in cfg.levels.iter() {
            let shear = CylinderShearConfig {
                level,
                formulation: formulation.clone(),
                t_end: cfg.t_end,
                solver: cfg.solver.clone(),
                jacobian_reuse: cfg.jacobian_reuse,
                verbose: cfg.verbose,
                ..CylinderShearConfig::default()
            };
            let run = run_shear(&shear, Some(&pb))?;
            let key = format!("{formulation}-L{level}");
            let mut row = Row::new();
            row.insert("formulation".into(), json!(formulation));
            row.insert("level".into(), json!(level));
            row.insert("h".into(), json!(run.h));
            row.insert("ndof".into(), json!(run.ndof));
            row.insert("nel".into(), json!(run.nel));
            let th = thesis_level(level);
            for t in SNAPSHOT_TIMES {
                let tk = format!("t{}", t as usize);
                let s = at_time(&run.samples, t);
                let area = s.map_or(f64::NAN, |s| s.area);
                let err_pct = 100.0 * area_error(area).abs();
                row.insert(format!("area_{tk}"), json!(area));
                row.insert(format!("err_{tk}_pct"), json!(err_pct));
                if let Some(th) = &th {
                    let th_err = th[format!("err_{tk}_pct")].as_f64().unwrap_or(f64::NAN);
                    row.insert(
                        format!("thesis_area_{tk}"),
                        th[format!("area_{tk}")].clone(),
                    );
                    row.insert(format!("thesis_err_{tk}_pct"), json!(th_err));
                }
            }
            let stretch = at_time(&run.samples, 2.0);
            let end = at_time(&run.samples, cfg.t_end);
            row.insert(
                "taylor_d_t2".into(),
                json!(stretch.map_or(f64::NAN, |s| s.taylor_d)),
            );
            let dev = end.map_or(f64::NAN, |s| s.radius_deviation);
            row.insert("radius_dev_t12".into(), json!(dev));
            row.insert("radius_dev_t12_over_h".into(), json!(dev / run.h));
            row.insert("steps".into(), json!(run.steps));
            let newton: usize = run.samples.iter().map(|s| s.newton_iterations).sum();
            row.insert(
                "newton_per_step".into(),
                json!(newton as f64 / run.steps.max(1) as f64),
            );
            row.insert("wall_s".into(), json!(run.wall_s));
            row.insert("assemble_s".into(), json!(run.assemble_s));
            row.insert("factor_s".into(), json!(run.factor_s));
            row.insert("solve_s".into(), json!(run.solve_s));
            row.insert("level_set_s".into(), json!(run.level_set_s));
            row.insert("factorisations".into(), json!(run.factorisations));
            row.insert(
                "failure".into(),
                json!(run.failure.clone().unwrap_or_default()),
            );
            if cfg.verbose {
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
                                s.newton_iterations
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
    pb.finish_and_clear();
    summarise(&mut result);
    let m = &mut result.meta;
    m.insert("key_columns".into(), json!(["formulation", "level"]));
    m.insert(
        "error_columns".into(),
        json!(["err_t0_pct", "err_t2_pct", "err_t12_pct"]),
    );
    m.insert(
        "time_columns".into(),
        json!(["wall_s", "assemble_s", "factor_s", "solve_s", "level_set_s"]),
    );
    m.insert("group_column".into(), json!("formulation"));
    m.insert("h_column".into(), json!("h"));
    m.insert("expected_slopes".into(), json!({}));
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
            "newton"
        ]),
    );
    m.insert("series".into(), Value::Object(series));
    m.insert("interfaces".into(), Value::Object(interfaces));
    m.insert(
        "title".into(),
        json!("Cylinder shear: solid area against thesis Table 4.1"),
    );
    m.insert(
        "description".into(),
        json!(format!(
            "Thesis §4.1 / SPEC §4: [−1,1]², disk r = 0.5, ν = 1, G = 4, walls ±0.5 for \
             t ≤ 2 then at rest, do-nothing left/right, Crank–Nicolson Δt = 0.1 to T = {}. \
             Formulations `thesis` (B = I in the solid, 0 in the fluid, φ passive) and \
             `blended` (H_ε(φ)G(B − I), ε = 1.5h, φ coupled). Area = ∫H(−φ) by sub-cell \
             integration of the Q2 level set; `err_*_pct` = |A − π/4|/(π/4) in %; \
             `thesis_*` are Table 4.1 (areas from ParaView, `references/thesis.json`). \
             `taylor_d_t2`: Taylor deformation at maximum stretch; `radius_dev_t12`: largest \
             deviation of the interface radius from 0.5 at the end (recovered when < 2h). \
             Linear solver `{}`; the times are the whole run of that level.",
            cfg.t_end, cfg.solver
        )),
    );
    Ok(result)
}

/// Suite `shear-sweeps` (thesis Figs. 28, 29): the cylinder-shear scene to maximum stretch
/// (t = 2) for ν ∈ {0.5, 1, 2} at G = 4 and G ∈ {1, 4, 10} at ν = 1, one level, one
/// formulation; the interfaces at t = 2 are overlaid per parameter in the report.
pub fn run_sweeps(
    level: usize,
    formulation: &str,
    solver: &str,
    verbose: bool,
) -> Result<SuiteResult, HarnessError> {
    let cases: Vec<(&str, f64)> = vec![
        ("nu", 0.5),
        ("nu", 1.0),
        ("nu", 2.0),
        ("G", 1.0),
        ("G", 4.0),
        ("G", 10.0),
    ];
    let mut result = SuiteResult::new("shear-sweeps");
    let pb = super::progress(cases.len() * 20, "shear-sweeps");
    let mut interfaces = serde_json::Map::new();
    for (param, value) in cases {
        let mut cfg = CylinderShearConfig {
            level,
            formulation: formulation.into(),
            t_end: 2.0,
            solver: solver.into(),
            verbose,
            ..CylinderShearConfig::default()
        };
        match param {
            "nu" => cfg.nu = value,
            _ => cfg.shear_modulus = value,
        }
        let run = run_shear(&cfg, Some(&pb))?;
        let s = at_time(&run.samples, 2.0);
        let mut row = Row::new();
        row.insert("param".into(), json!(param));
        row.insert("value".into(), json!(value));
        row.insert("nu".into(), json!(cfg.nu));
        row.insert("G".into(), json!(cfg.shear_modulus));
        row.insert("level".into(), json!(level));
        row.insert("formulation".into(), json!(formulation));
        row.insert(
            "taylor_d_t2".into(),
            json!(s.map_or(f64::NAN, |s| s.taylor_d)),
        );
        let area = s.map_or(f64::NAN, |s| s.area);
        row.insert("area_t2".into(), json!(area));
        row.insert("err_t2_pct".into(), json!(100.0 * area_error(area).abs()));
        row.insert("wall_s".into(), json!(run.wall_s));
        row.insert(
            "failure".into(),
            json!(run.failure.clone().unwrap_or_default()),
        );
        result.rows.push(row);
        let mut snaps = serde_json::Map::new();
        for (t, lines) in &run.interfaces {
            snaps.insert(format!("{t:.1}"), polylines_json(lines));
        }
        interfaces.insert(format!("{param}={value}"), Value::Object(snaps));
    }
    pb.finish_and_clear();
    let m = &mut result.meta;
    m.insert("key_columns".into(), json!(["param", "value"]));
    m.insert("error_columns".into(), json!([]));
    m.insert("time_columns".into(), json!(["wall_s"]));
    m.insert("interfaces".into(), Value::Object(interfaces));
    m.insert(
        "title".into(),
        json!("Cylinder shear: viscosity and shear-modulus sweeps at maximum stretch"),
    );
    m.insert(
        "description".into(),
        json!(format!(
            "Thesis Figs. 28–29: the cylinder-shear scene at level {level}, formulation \
             `{formulation}`, to t = 2 (maximum stretch), for ν ∈ {{0.5, 1, 2}} at G = 4 and \
             G ∈ {{1, 4, 10}} at ν = 1. A stiffer solid (larger G) or a less viscous fluid \
             (smaller ν) deforms less: `taylor_d_t2` is the Taylor deformation of the \
             interface at t = 2."
        )),
    );
    Ok(result)
}

/// The summary from the rows: per formulation whether its area error is below the thesis'
/// at every level and time (and no run failed), and how many formulations are; the issue
/// asks for at least one.
pub fn summarise(result: &mut SuiteResult) {
    let mut formulations: Vec<String> = Vec::new();
    for row in &result.rows {
        if let Some(f) = row["formulation"].as_str() {
            if !formulations.iter().any(|g| g == f) {
                formulations.push(f.to_string());
            }
        }
    }
    let below = |row: &Row| {
        row["failure"].as_str().is_none_or(str::is_empty)
            && ["t0", "t2", "t12"].iter().all(|t| {
                let ours = row[&format!("err_{t}_pct")].as_f64();
                let thesis = row[&format!("thesis_err_{t}_pct")].as_f64();
                matches!((ours, thesis), (Some(o), Some(th)) if o < th)
            })
    };
    let mut n = 0;
    for f in &formulations {
        let ok = result
            .rows
            .iter()
            .filter(|r| r["formulation"].as_str() == Some(f))
            .all(below);
        n += ok as usize;
        result
            .summary
            .insert(format!("below_thesis_{f}"), json!(ok as u8));
    }
    result
        .summary
        .insert("formulations_below_thesis".into(), json!(n));
    result
        .summary
        .insert("formulations_below_thesis_floor".into(), json!(1));
}

/// Adds the rows, series and interfaces of `other` (the same suite run on other levels,
/// e.g. the level-6 runs done separately) to `result`, rows ordered by formulation and
/// level, and recomputes the summary.
pub fn merge(result: &mut SuiteResult, other: &SuiteResult) {
    for row in &other.rows {
        let key = |r: &Row| (r["formulation"].clone(), r["level"].clone());
        result.rows.retain(|r| key(r) != key(row));
        result.rows.push(row.clone());
    }
    result.rows.sort_by_key(|r| {
        (
            r["formulation"].as_str().unwrap_or("").to_string(),
            r["level"].as_u64().unwrap_or(0),
        )
    });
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
}
