//! Suite `rest-state`: a disk at rest in fluid at rest must stay at rest.
//!
//! The cylinder-shear scene (SPEC §4) with the walls at rest: a disk r = 0.5 in [−1, 1]²,
//! ν = 1, G = 4, Crank–Nicolson Δt = 0.1, nothing moving at t = 0 and no forcing. B is
//! isotropic everywhere at the start (B = H_h I for `thesis`, a smoothed or sharp Q2 solid
//! indicator H_h; B = I for `blended`), so the solid stress has no deviatoric part and the
//! exact solution is u ≡ 0 with B and φ unchanged. The discrete model reproduces that
//! exactly when the isotropic part of the stress is carried by the pressure
//! (`eulerfsi::solid::elastic::StressForm::Deviatoric`): the residual of the rest state is zero in
//! every row. The thesis' full stress G·B is not balanced by a P1disc pressure (H_h is not
//! in that space), so the disk starts to move and loses area; the `stress=full` rows show by
//! how much. Judged: max|u| and |ΔA/A₀| over 20 steps ≤ 1e-12 for every formulation with the
//! default (deviatoric) stress.

use serde::Serialize;
use serde_json::json;

use super::area_table::variant_label;
use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{make_solver, HarnessError, Levels};
use crate::progress::Progress;
use crate::results::{Bound, Meta, Row, SuiteResult};
use crate::setups::cylinder_shear::{CylinderShear, CylinderShearConfig};
use eulerfsi::fem::dofmap::Field;
use eulerfsi::solid::elastic::StressForm;

/// Steps of each run.
pub const STEPS: usize = 20;

/// The bound on max|u| and |ΔA/A₀|.
pub const TOLERANCE: f64 = 1e-12;

/// One run: a formulation, level and stress form.
#[derive(Debug, Clone, Serialize)]
pub struct RestRow {
    pub formulation: String,
    pub level: usize,
    /// `stress=full` for the thesis' full stress; empty for the default (deviatoric).
    pub variant: String,
    pub ndof: usize,
    /// max |u| at the Q2 nodes after the first step and over the run.
    pub u_max_step1: f64,
    pub u_max: f64,
    /// max |A(t) − A(0)|/A(0) over the run.
    pub area_change_rel: f64,
    /// (A(T) − A(0))/A(0) at the end, with its sign.
    pub area_change_end: f64,
    pub newton_iterations: usize,
    pub wall_s: f64,
    pub failure: String,
}

pub struct RestStateConfig {
    pub levels: Levels,
    pub formulations: Vec<String>,
    /// Also run the thesis' full stress, to show the defect the deviatoric form removes.
    pub with_full_stress: bool,
    pub model: CylinderShearConfig,
}

impl Default for RestStateConfig {
    fn default() -> Self {
        Self {
            levels: Levels { first: 3, last: 5 },
            formulations: vec!["thesis".into(), "thesis-sharp".into(), "blended".into()],
            with_full_stress: true,
            model: CylinderShearConfig::default(),
        }
    }
}

fn run_one(cfg: &CylinderShearConfig) -> Result<RestRow, HarnessError> {
    let started = std::time::Instant::now();
    let scene = CylinderShear::new(cfg)?;
    let problem = scene.problem();
    let mut state = problem.start(&scene.mesh, 0.0)?;
    let mut solver = make_solver(&cfg.solver, state.dofs())?;
    let area = |state: &eulerfsi::solid::fluid_solid::FluidSolidState| {
        super::area_table::shape_sample(state, cfg.radius, 0).0.area
    };
    let a0 = area(&state);
    let (o1, o2) = {
        let d = state.dofs();
        (d.offset(Field::U1), d.offset(Field::U2))
    };
    let n_q2 = state.dofs().n_q2_nodes;
    let speed = |x: &[f64]| {
        (0..n_q2)
            .map(|i| x[o1 + i].hypot(x[o2 + i]))
            .fold(0.0f64, f64::max)
    };
    let mut row = RestRow {
        formulation: cfg.formulation.clone(),
        level: cfg.level,
        variant: variant_label(cfg),
        ndof: state.n_model_dofs(),
        u_max_step1: f64::NAN,
        u_max: 0.0,
        area_change_rel: 0.0,
        area_change_end: 0.0,
        newton_iterations: 0,
        wall_s: 0.0,
        failure: String::new(),
    };
    for step in 0..STEPS {
        match scene.step(&problem, &mut state, solver.as_mut()) {
            Ok(reports) => {
                row.newton_iterations += reports.iter().map(|r| r.iterations).sum::<usize>()
            }
            Err(e) => {
                row.failure = format!("step {}: {e}", step + 1);
                break;
            }
        }
        let u = speed(&state.base.x);
        if step == 0 {
            row.u_max_step1 = u;
        }
        row.u_max = row.u_max.max(u);
        let change = (area(&state) - a0) / a0;
        row.area_change_rel = row.area_change_rel.max(change.abs());
        row.area_change_end = change;
    }
    row.wall_s = started.elapsed().as_secs_f64();
    Ok(row)
}

pub fn run(cfg: &RestStateConfig) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new("rest-state");
    let forms: &[StressForm] = if cfg.with_full_stress {
        &[StressForm::Deviatoric, StressForm::Full]
    } else {
        &[StressForm::Deviatoric]
    };
    // a run costs about 4^level
    let units = |level: usize| 1u64 << (2 * level);
    let pb = Progress::new(
        "rest-state",
        (cfg.formulations.len() * forms.len()) as u64 * cfg.levels.iter().map(units).sum::<u64>(),
    );
    for &stress_form in forms {
        for formulation in &cfg.formulations {
            for level in cfg.levels.iter() {
                let shear = CylinderShearConfig {
                    level,
                    formulation: formulation.clone(),
                    wall_speed: 0.0,
                    stress_form,
                    ..cfg.model.clone()
                };
                pb.set_message(format!("{formulation} L{level} {}", variant_label(&shear)));
                let row = run_one(&shear)?;
                result.push_row(&row);
                pb.inc(units(level));
            }
        }
    }
    pb.finish_and_clear();
    summarise(&mut result);
    result.set_meta(Meta {
        key_columns: vec!["formulation", "level", "variant"],
        error_columns: vec!["u_max".into(), "area_change_rel".into()],
        time_columns: vec!["wall_s"],
        title: "Rest state: a disk at rest stays at rest".into(),
        description: format!(
            "The cylinder-shear scene (SPEC §4) with the walls at rest: disk r = 0.5, ν = 1, \
             G = 4, Crank–Nicolson Δt = 0.1, {STEPS} steps from rest with an isotropic B \
             (B = H_h I, thesis; B = I, blended). The exact solution is u ≡ 0. With the \
             isotropic part of the solid stress in the pressure (deviatoric stress, the \
             default) the rest state is an exact discrete solution; the thesis' full stress \
             G·B (`variant` stress=full) is not balanced by the P1disc pressure and drives a \
             spurious flow that changes the area. `u_max`: max |u| at the nodes over the \
             run; `area_change_rel`: max |A(t) − A(0)|/A(0); `area_change_end`: signed, at \
             t = {}. Judged: both ≤ {TOLERANCE:e} for the default stress.",
            STEPS as f64 * cfg.model.dt
        ),
        ..Meta::default()
    });
    result.set_bounds(bounds(&result));
    Ok(result)
}

/// The rows of the default (deviatoric) stress.
fn default_rows(rows: &[Row]) -> Vec<&Row> {
    rows.iter()
        .filter(|r| r["variant"].as_str().is_none_or(str::is_empty))
        .collect()
}

/// The largest u_max and area change over the default (deviatoric) rows, and the same for
/// the full stress as information.
pub fn summarise(result: &mut SuiteResult) {
    let max_of = |rows: &[&Row], col: &str| {
        rows.iter()
            .map(|r| r[col].as_f64().unwrap_or(f64::NAN))
            .fold(0.0f64, |m, v| if v.is_nan() { f64::NAN } else { m.max(v) })
    };
    let default = default_rows(&result.rows);
    let full: Vec<&Row> = result
        .rows
        .iter()
        .filter(|r| r["variant"].as_str() == Some("stress=full"))
        .collect();
    let s = &mut result.summary;
    if !default.is_empty() {
        let failed = default
            .iter()
            .filter(|r| r["failure"].as_str().is_some_and(|f| !f.is_empty()))
            .count();
        s.insert("u_max".into(), json!(max_of(&default, "u_max")));
        s.insert(
            "area_change_rel".into(),
            json!(max_of(&default, "area_change_rel")),
        );
        s.insert("failed_runs".into(), json!(failed));
    }
    if !full.is_empty() {
        s.insert("u_max_full_stress".into(), json!(max_of(&full, "u_max")));
        s.insert(
            "area_change_rel_full_stress".into(),
            json!(max_of(&full, "area_change_rel")),
        );
    }
}

/// Over the default rows: max|u| and |ΔA/A₀| at most [`TOLERANCE`], no failed run.
pub fn bounds(result: &SuiteResult) -> Vec<Bound> {
    if default_rows(&result.rows).is_empty() {
        return Vec::new();
    }
    vec![
        Bound::ceiling("u_max", json!(TOLERANCE)),
        Bound::ceiling("area_change_rel", json!(TOLERANCE)),
        Bound::ceiling("failed_runs", json!(0)),
    ]
}

/// Suite `rest-state`.
pub struct RestState;

impl Suite for RestState {
    fn name(&self) -> &'static str {
        "rest-state"
    }
    fn description(&self) -> &'static str {
        "a disk at rest in fluid at rest stays at rest (every formulation; the full stress beside)"
    }
    /// Nightly: levels 3–5; quick: 3–4.
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let last = if plan.is_quick() { 4 } else { 5 };
        vec![SuiteOptions::on(Levels { first: 3, last }, plan)]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        let defaults = RestStateConfig::default();
        run(&RestStateConfig {
            levels: o.levels.unwrap_or(defaults.levels),
            formulations: if o.formulations.is_empty() {
                defaults.formulations
            } else {
                o.formulations.clone()
            },
            with_full_stress: o.elastic.stress_form.is_none(),
            model: o.elastic_model(),
        })
    }
    fn bounds(&self, r: &SuiteResult) -> Vec<Bound> {
        bounds(r)
    }
}
