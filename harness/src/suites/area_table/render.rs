//! How the report shows `area-table`: Table 4.1 side by side with the thesis, the model
//! notes, the convergence in Δt, and the figures after the thesis' Figs. 13–21 and 26–27
//! (solid area and % area change against time per level, the interface at t = 0, 2, 12 per
//! level, the levels overlaid at maximum stretch).
//!
//! The data come from the suite's `meta.series` (rows `[t, area, area_err_pct, …]` keyed
//! `<formulation>-L<level>`) and `meta.interfaces` (`{key: {"t": [{closed, points}]}}`), so
//! a report can be redrawn from the stored JSON alone.

use std::io;
use std::path::Path;

use serde_json::Value;

use crate::plots::interfaces::{self, CurveGroup};
use crate::plots::lines::{self, Curve};
use crate::plots::{save, PlotFile};
use crate::results::SuiteResult;

/// Column `col` of every series in `meta.series` against its time column.
fn series_curves(result: &SuiteResult, col: usize) -> Vec<Curve> {
    let Some(Value::Object(series)) = result.meta.get("series") else {
        return Vec::new();
    };
    series
        .iter()
        .map(|(key, rows)| {
            let points = rows
                .as_array()
                .map(|rows| {
                    rows.iter()
                        .filter_map(|r| Some((r.get(0)?.as_f64()?, r.get(col)?.as_f64()?)))
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .collect()
                })
                .unwrap_or_default();
            (key.clone(), points)
        })
        .collect()
}

/// The interface polylines stored for `key` at time `t` (as text, e.g. "2.0").
pub fn interface(result: &SuiteResult, key: &str, t: &str) -> Vec<Vec<(f64, f64)>> {
    let Some(lines) = result
        .meta
        .get("interfaces")
        .and_then(|i| i.get(key))
        .and_then(|k| k.get(t))
        .and_then(Value::as_array)
    else {
        return Vec::new();
    };
    lines
        .iter()
        .filter_map(|l| {
            let closed = l["closed"].as_bool().unwrap_or(false);
            let mut pts: Vec<(f64, f64)> = l["points"]
                .as_array()?
                .iter()
                .filter_map(|p| Some((p.get(0)?.as_f64()?, p.get(1)?.as_f64()?)))
                .collect();
            if closed {
                if let Some(&first) = pts.first() {
                    pts.push(first);
                }
            }
            Some(pts)
        })
        .collect()
}

pub fn interface_keys(result: &SuiteResult) -> Vec<String> {
    match result.meta.get("interfaces") {
        Some(Value::Object(m)) => m.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

/// The figures of `area-table`.
pub fn figures(result: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
    let mut out = Vec::new();
    let exact = std::f64::consts::PI * 0.25;
    save(
        dir,
        format!("{stem}-area.svg"),
        lines::line_chart(
            "Solid area against time (thesis Fig. 26)",
            "t",
            "area",
            &series_curves(result, 1),
            Some((exact, "π/4")),
        )
        .ok(),
        "Solid area against time per formulation and level".into(),
        &mut out,
    )?;
    save(
        dir,
        format!("{stem}-area-loss.svg"),
        lines::line_chart(
            "Area change against time, % (thesis Fig. 27)",
            "t",
            "(A − π/4)/(π/4) [%]",
            &series_curves(result, 2),
            Some((0.0, "exact")),
        )
        .ok(),
        "Area change in % against time".into(),
        &mut out,
    )?;
    let keys = interface_keys(result);
    for key in &keys {
        let groups: Vec<CurveGroup> = ["0.0", "2.0", "12.0"]
            .iter()
            .map(|t| (format!("t = {t}"), interface(result, key, t)))
            .filter(|(_, l)| !l.is_empty())
            .collect();
        save(
            dir,
            format!("{stem}-interface-{key}.svg"),
            interfaces::interface_chart(&format!("Interface, {key}"), &groups).ok(),
            format!("Interface at t = 0, 2, 12: {key}"),
            &mut out,
        )?;
    }
    // overlay of the levels at t = 2, per formulation
    let mut formulations: Vec<&str> = keys.iter().filter_map(|k| k.split("-L").next()).collect();
    formulations.dedup();
    for f in formulations {
        let groups: Vec<CurveGroup> = keys
            .iter()
            .filter(|k| k.starts_with(&format!("{f}-L")))
            .map(|k| (k.clone(), interface(result, k, "2.0")))
            .filter(|(_, l)| !l.is_empty())
            .collect();
        save(
            dir,
            format!("{stem}-levels-t2-{f}.svg"),
            interfaces::interface_chart(&format!("Interface at t = 2, levels ({f})"), &groups).ok(),
            format!("Interface at maximum stretch, all levels, {f}"),
            &mut out,
        )?;
    }
    Ok(out)
}

/// Table 4.1 side by side: per formulation, level and time step, our area and error at
/// t = 0, 2, 12 beside the thesis', the shape at maximum stretch and at the end, B's
/// smallest eigenvalue, and the cost of the run (accuracy beside speed); then the model
/// choices in words, and the convergence in Δt with the Δt → 0 values.
pub fn area_table_markdown(result: &SuiteResult) -> String {
    let f = |row: &crate::results::Row, k: &str, digits: usize| -> String {
        match row.get(k).and_then(Value::as_f64) {
            Some(v) if v.is_finite() => format!("{v:.digits$}"),
            _ => "—".into(),
        }
    };
    let e = |row: &crate::results::Row, k: &str| -> String {
        match row.get(k).and_then(Value::as_f64) {
            Some(v) if v.is_finite() => format!("{v:.1e}"),
            _ => "—".into(),
        }
    };
    let mut md = String::from(
        "| formulation | variant | level | Δt | NDOF | NEL | A(0) | err % (thesis) | A(2) | err % (thesis) | A(12) | err % (thesis) | Taylor D(2) | max \\|r − 0.5\\|(12) / h | min λ(B) | wall s | Newton/step | factorisations | factor s | failure |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for row in &result.rows {
        let text = |k: &str| {
            row.get(k).map_or(String::new(), |v| match v {
                Value::String(s) => s.clone(),
                Value::Null => String::new(),
                other => other.to_string(),
            })
        };
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} ({}) | {} | {} ({}) | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            text("formulation"),
            text("variant"),
            text("level"),
            text("dt"),
            text("ndof"),
            text("nel"),
            f(row, "area_t0", 4),
            f(row, "err_t0_pct", 4),
            f(row, "thesis_err_t0_pct", 2),
            f(row, "area_t2", 4),
            f(row, "err_t2_pct", 4),
            f(row, "thesis_err_t2_pct", 2),
            f(row, "area_t12", 4),
            f(row, "err_t12_pct", 4),
            f(row, "thesis_err_t12_pct", 2),
            f(row, "taylor_d_t2", 4),
            f(row, "radius_dev_t12_over_h", 3),
            e(row, "b_min_eig"),
            f(row, "wall_s", 1),
            f(row, "newton_per_step", 2),
            text("factorisations"),
            f(row, "factor_s", 1),
            crate::format::escape(&text("failure")),
        ));
    }
    md.push('\n');
    md.push_str(AREA_TABLE_MODEL_NOTES);
    md.push_str(&dt_convergence_markdown(result));
    md
}

/// The model choices behind the table, for the reader of the report (the code says the
/// same beside the terms: `eulerfsi::solid::elastic`, `eulerfsi::solid::fluid_solid`).
const AREA_TABLE_MODEL_NOTES: &str = "\
**The model behind these numbers.** *Stress in the pressure*: both formulations put the \
isotropic part of the solid stress into the pressure unknown (deviatoric stress G dev S, \
p̃ = p − ½ G tr S; outputs add it back). The continuous u and B are unchanged, but a disk \
at rest with an isotropic B is now an exact discrete equilibrium (suite `rest-state`); with \
the thesis' full stress G·B a Q2 solid indicator is not balanced by the P1disc pressure, \
and the spurious flow it drives was most of the area loss of the `thesis` formulation \
before (0.11 % of 0.13 % at level 3, t = 2). *Blended relaxation*: B relaxes toward I with \
a fixed time τ_r = 0.2 (not Δt) only where φ > ε, ramped in up to φ = 4ε, so the solid's \
equation and the band where H_ε(φ) weighs the stress are left untouched (the earlier \
relaxation over one Δt reached into the solid's half of the band and made the model change \
with Δt: Taylor D(2) at level 3 went 0.224 → 0.298 as Δt went 0.1 → 0.0125). *Boundary \
data*: B (and φ in `blended`) are fixed only at inflow nodes (u·n < 0), since their \
equations are hyperbolic. *Viscous form*: symmetric, 2ν D(u):D(v), by default: its natural \
condition on the open sides is σn = 0 (no traction), the physical free outflow of a shear \
cell; the gradient form ν∇u:∇v imposes ν∂ₙu − pn = 0 instead, which is not traction-free \
for a shear flow and changes the stretch (rows with `variant` viscous=gradient). *B \
stabilisation*: Galerkin by default; `variant` b=supg(δ) / b=sd(δ) rows show SUPG and \
streamline diffusion. `min λ(B)` is the smallest eigenvalue of B over the nodes and the \
run: negative where the Galerkin B oscillates at the interface jump.\n\n";

/// Per formulation, variant and level with two or more time steps: Taylor D(2), A(12) and
/// max|r − 0.5|(12) against Δt, their observed order and the Δt → 0 value.
fn dt_convergence_markdown(result: &SuiteResult) -> String {
    use std::collections::BTreeMap;
    let mut by_run: BTreeMap<(String, String, u64), Vec<&crate::results::Row>> = BTreeMap::new();
    for row in &result.rows {
        let s = |k: &str| row.get(k).and_then(Value::as_str).unwrap_or("").to_string();
        let level = row.get("level").and_then(Value::as_u64).unwrap_or(0);
        by_run
            .entry((s("formulation"), s("variant"), level))
            .or_default()
            .push(row);
    }
    let mut md = String::new();
    for ((formulation, variant, level), mut rows) in by_run {
        if rows.len() < 2 {
            continue;
        }
        let num =
            |r: &crate::results::Row, k: &str| r.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
        rows.sort_by(|a, b| num(b, "dt").total_cmp(&num(a, "dt")));
        if md.is_empty() {
            md.push_str(
                "**Convergence in Δt** (Crank–Nicolson): per formulation and level, the values \
                 at each Δt, the observed order from the three smallest steps and the Δt → 0 \
                 value (Richardson, order 2, from the two smallest).\n\n\
                 | formulation | variant | level | quantity | values (Δt ↓) | order | Δt → 0 |\n\
                 |---|---|---|---|---|---|---|\n",
            );
        }
        let n = rows.len();
        for (col, label) in [
            ("taylor_d_t2", "Taylor D(2)"),
            ("area_t12", "A(12)"),
            ("radius_dev_t12", "max |r − 0.5|(12)"),
        ] {
            let values: Vec<String> = rows
                .iter()
                .map(|r| format!("{}: {:.6}", num(r, "dt"), num(r, col)))
                .collect();
            let order = if n >= 3 {
                crate::convergence::observed_order_dt([
                    (num(rows[n - 3], "dt"), num(rows[n - 3], col)),
                    (num(rows[n - 2], "dt"), num(rows[n - 2], col)),
                    (num(rows[n - 1], "dt"), num(rows[n - 1], col)),
                ])
                .map_or("—".to_string(), |o| format!("{o:.2}"))
            } else {
                "—".to_string()
            };
            let r = num(rows[n - 2], "dt") / num(rows[n - 1], "dt");
            let dt0 =
                crate::convergence::richardson_dt0(num(rows[n - 2], col), num(rows[n - 1], col), r);
            md.push_str(&format!(
                "| {formulation} | {variant} | {level} | {label} | {} | {order} | {dt0:.6} |\n",
                values.join(", ")
            ));
        }
    }
    if !md.is_empty() {
        md.push('\n');
    }
    md
}
