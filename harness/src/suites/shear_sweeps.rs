//! Suite `shear-sweeps` (thesis Figs. 28, 29): the cylinder-shear scene to maximum
//! stretch for several viscosities and shear moduli, the interfaces at t = 2 overlaid per
//! parameter in the report.

use std::io;
use std::path::Path;

use serde::Serialize;
use serde_json::Value;

use super::area_table::render::{interface, interface_keys};
use super::area_table::{area_error, at_time, polylines_json, run_shear, step_units};
use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{HarnessError, Levels};
use crate::plots::interfaces::{self, CurveGroup};
use crate::plots::{save, PlotFile};
use crate::progress::Progress;
use crate::results::{Bound, Meta, SuiteResult};
use crate::setups::cylinder_shear::CylinderShearConfig;

/// One case: a parameter and its value.
#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    /// `nu` or `G`.
    pub param: &'static str,
    pub value: f64,
    pub nu: f64,
    #[serde(rename = "G")]
    pub shear_modulus: f64,
    pub level: usize,
    pub formulation: String,
    pub taylor_d_t2: f64,
    pub area_t2: f64,
    pub err_t2_pct: f64,
    pub wall_s: f64,
    pub failure: String,
}

/// The cylinder-shear scene to maximum stretch (t = 2) for ν ∈ {0.5, 1, 2} at G = 4 and G ∈ {1, 4, 10} at ν = 1, one level, one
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
    let pb = Progress::new("shear-sweeps", cases.len() as u64 * 20 * step_units(level));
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
        let area = s.map_or(f64::NAN, |s| s.area);
        result.push_row(&SweepRow {
            param,
            value,
            nu: cfg.nu,
            shear_modulus: cfg.shear_modulus,
            level,
            formulation: formulation.to_string(),
            taylor_d_t2: s.map_or(f64::NAN, |s| s.taylor_d),
            area_t2: area,
            err_t2_pct: 100.0 * area_error(area).abs(),
            wall_s: run.wall_s,
            failure: run.failure.clone().unwrap_or_default(),
        });
        let mut snaps = serde_json::Map::new();
        for (t, lines) in &run.interfaces {
            snaps.insert(format!("{t:.1}"), polylines_json(lines));
        }
        interfaces.insert(format!("{param}={value}"), Value::Object(snaps));
    }
    pb.finish_and_clear();
    result
        .meta
        .insert("interfaces".into(), Value::Object(interfaces));
    result.set_meta(Meta {
        key_columns: vec!["param", "value"],
        error_columns: Vec::new(),
        time_columns: vec!["wall_s"],
        title: "Cylinder shear: viscosity and shear-modulus sweeps at maximum stretch".into(),
        description: format!(
            "Thesis Figs. 28–29: the cylinder-shear scene at level {level}, formulation \
             `{formulation}`, to t = 2 (maximum stretch), for ν ∈ {{0.5, 1, 2}} at G = 4 and \
             G ∈ {{1, 4, 10}} at ν = 1. A stiffer solid (larger G) or a less viscous fluid \
             (smaller ν) deforms less: `taylor_d_t2` is the Taylor deformation of the \
             interface at t = 2."
        ),
        ..Meta::default()
    });
    Ok(result)
}

/// The interfaces at t = 2 overlaid, one figure per parameter.
pub fn figures(result: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
    let mut out = Vec::new();
    let keys = interface_keys(result);
    for param in ["nu", "G"] {
        let groups: Vec<CurveGroup> = keys
            .iter()
            .filter(|k| k.starts_with(&format!("{param}=")))
            .map(|k| (k.clone(), interface(result, k, "2.0")))
            .filter(|(_, l)| !l.is_empty())
            .collect();
        let fig = if param == "nu" { 28 } else { 29 };
        save(
            dir,
            format!("{stem}-{param}.svg"),
            interfaces::interface_chart(
                &format!("Interface at t = 2 for {param} (thesis Fig. {fig})"),
                &groups,
            )
            .ok(),
            format!("Interfaces at maximum stretch for the {param} sweep"),
            &mut out,
        )?;
    }
    Ok(out)
}

/// Suite `shear-sweeps`.
pub struct ShearSweeps;

impl Suite for ShearSweeps {
    fn name(&self) -> &'static str {
        "shear-sweeps"
    }
    fn description(&self) -> &'static str {
        "cylinder shear at maximum stretch for ν ∈ {0.5, 1, 2} and G ∈ {1, 4, 10} (thesis Figs. 28–29)"
    }
    /// Nightly: level 4; quick: level 3.
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let level = if plan.is_quick() { 3 } else { 4 };
        vec![SuiteOptions::on(
            Levels {
                first: level,
                last: level,
            },
            plan,
        )]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        run_sweeps(
            o.levels.map(|l| l.last).unwrap_or(4),
            o.formulations.first().map_or("thesis", |f| f.as_str()),
            &o.solver,
            o.verbose,
        )
    }
    /// None: the figures are the result.
    fn bounds(&self, _: &SuiteResult) -> Vec<Bound> {
        Vec::new()
    }
    fn plots(&self, r: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
        figures(r, dir, stem)
    }
}
