//! The stability map in the report: the frontier table (per scene, formulation, level, G
//! and reinitialisation: the largest wall speed and time step that ran to T, and why the
//! next larger failed), the table of every cell, and one SVG heat map per scene and level
//! (failure time over Δt × v_wall, one panel per formulation, G and reinitialisation).

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::io;
use std::path::Path;

use serde_json::Value;

use crate::plots::heat_map::{category_map_svg, CategoryPanel};
use crate::plots::{save, PlotFile};
use crate::results::{Row, SuiteResult};

fn text(row: &Row, k: &str) -> String {
    row.get(k).and_then(Value::as_str).unwrap_or("").to_string()
}

fn num(row: &Row, k: &str) -> f64 {
    row.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

/// Whether the cell ran to its end.
fn ran(row: &Row) -> bool {
    row.get("failure").and_then(Value::as_str) == Some("")
}

/// A number as the grid gave it (0.1, not 0.1000).
fn short(v: f64) -> String {
    format!("{v}")
}

/// The cells of one group (scene, formulation, level, G, reinitialisation).
type GroupKey = (String, String, u64, String, String);

fn group_key(row: &Row) -> GroupKey {
    (
        text(row, "scene"),
        text(row, "formulation"),
        num(row, "level") as u64,
        short(num(row, "G")),
        text(row, "reinit"),
    )
}

/// The distinct values of a numeric column, ascending.
fn distinct(rows: &[&Row], k: &str) -> Vec<f64> {
    let mut v: Vec<f64> = rows
        .iter()
        .map(|r| num(r, k))
        .filter(|x| x.is_finite())
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn find<'a>(rows: &[&'a Row], v: f64, dt: f64) -> Option<&'a Row> {
    rows.iter()
        .copied()
        .find(|r| num(r, "v_wall") == v && num(r, "dt") == dt)
}

/// "t = 3.2 (area)" for a failed cell.
fn failed_at(row: &Row) -> String {
    format!("t = {:.2} ({})", num(row, "t_reached"), text(row, "reason"))
}

/// The frontier of one group: (largest v_wall with a Δt that ran to T, the largest such Δt,
/// the next larger Δt at that speed, the next larger speed's best cell).
fn frontier(rows: &[&Row]) -> [String; 4] {
    let (vs, dts) = (distinct(rows, "v_wall"), distinct(rows, "dt"));
    let best = vs.iter().rev().find_map(|&v| {
        dts.iter()
            .rev()
            .find(|&&dt| find(rows, v, dt).is_some_and(ran))
            .map(|&dt| (v, dt))
    });
    let Some((v, dt)) = best else {
        let first = vs
            .first()
            .and_then(|&v| dts.first().and_then(|&dt| find(rows, v, dt)));
        return [
            "none".into(),
            "—".into(),
            "—".into(),
            first.map_or("—".into(), |r| {
                format!(
                    "v_wall = {}, Δt = {}: {}",
                    short(num(r, "v_wall")),
                    short(num(r, "dt")),
                    failed_at(r)
                )
            }),
        ];
    };
    let next_dt = dts
        .iter()
        .find(|&&d| d > dt)
        .and_then(|&d| find(rows, v, d).map(|r| format!("Δt = {}: {}", short(d), failed_at(r))))
        .unwrap_or_else(|| "(largest Δt of the grid)".into());
    let next_v = vs
        .iter()
        .find(|&&w| w > v)
        .map(|&w| {
            // the faster wall's cell that got furthest
            dts.iter()
                .filter_map(|&d| find(rows, w, d))
                .max_by(|a, b| num(a, "t_reached").total_cmp(&num(b, "t_reached")))
                .map_or("—".into(), |r| {
                    format!(
                        "v_wall = {}, Δt = {}: {}",
                        short(w),
                        short(num(r, "dt")),
                        failed_at(r)
                    )
                })
        })
        .unwrap_or_else(|| "(fastest wall of the grid)".into());
    [short(v), short(dt), next_dt, next_v]
}

/// The report section: the frontier, then every cell.
pub fn markdown(r: &SuiteResult) -> String {
    let mut s = String::new();
    let groups: BTreeSet<GroupKey> = r.rows.iter().map(group_key).collect();
    let _ = writeln!(
        s,
        "Frontier: for each scene, formulation, level, G and reinitialisation, the fastest \
         wall whose run reached T at some Δt of the grid, the largest such Δt, and where the \
         next larger step (same wall) and the next faster wall (its best Δt) failed.\n"
    );
    let _ = writeln!(
        s,
        "| scene | formulation | level | G | reinit | largest v_wall to T | largest Δt to T | next larger Δt | next faster wall |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for g in &groups {
        let rows: Vec<&Row> = r.rows.iter().filter(|row| &group_key(row) == g).collect();
        let [v, dt, next_dt, next_v] = frontier(&rows);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {v} | {dt} | {next_dt} | {next_v} |",
            g.0, g.1, g.2, g.3, g.4
        );
    }
    let _ = writeln!(
        s,
        "\n<details><summary>Every cell ({} runs)</summary>\n",
        r.rows.len()
    );
    let _ = writeln!(
        s,
        "| scene | level | formulation | reinit | G | v_wall | Δt | t_reached | reason | wall_s | max ΔA % | |∇φ| range | failure |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {} | {:.1} | {:.3} | [{:.2}, {:.2}] | {} |",
            text(row, "scene"),
            num(row, "level"),
            text(row, "formulation"),
            text(row, "reinit"),
            short(num(row, "G")),
            short(num(row, "v_wall")),
            short(num(row, "dt")),
            num(row, "t_reached"),
            if ran(row) { "ran to T".into() } else { text(row, "reason") },
            num(row, "wall_s"),
            num(row, "max_area_change_pct"),
            num(row, "grad_phi_min"),
            num(row, "grad_phi_max"),
            text(row, "failure").replace('|', "\\|"),
        );
    }
    let _ = writeln!(s, "\n</details>");
    s
}

/// One SVG per scene and level: a panel per formulation, G and reinitialisation, each over
/// Δt (x) × v_wall (y), the colour the time reached over T (light green: ran to T).
pub fn heat_maps(r: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
    let mut out = Vec::new();
    let pages: BTreeSet<(String, u64)> = r
        .rows
        .iter()
        .map(|row| (text(row, "scene"), num(row, "level") as u64))
        .collect();
    for (scene, level) in pages {
        let rows: Vec<&Row> = r
            .rows
            .iter()
            .filter(|row| text(row, "scene") == scene && num(row, "level") as u64 == level)
            .collect();
        let groups: BTreeSet<GroupKey> = rows.iter().map(|row| group_key(row)).collect();
        let formulations: BTreeSet<String> = groups.iter().map(|g| g.1.clone()).collect();
        let mut panels = Vec::new();
        for g in &groups {
            let cells: Vec<&Row> = rows
                .iter()
                .copied()
                .filter(|row| &group_key(row) == g)
                .collect();
            let (dts, vs) = (distinct(&cells, "dt"), distinct(&cells, "v_wall"));
            let mut values = Vec::new();
            let mut marks = Vec::new();
            for &v in &vs {
                for &dt in &dts {
                    match find(&cells, v, dt) {
                        Some(c) => {
                            let fraction = if ran(c) {
                                1.0
                            } else {
                                // a failed cell never shows as "ran to T"
                                (num(c, "t_reached") / num(c, "t_end")).clamp(0.0, 0.999)
                            };
                            values.push(Some(fraction));
                            marks.push(if ran(c) {
                                "T".into()
                            } else {
                                format!("{} {:.1}", text(c, "reason"), num(c, "t_reached"))
                            });
                        }
                        None => {
                            values.push(None);
                            marks.push(String::new());
                        }
                    }
                }
            }
            panels.push(CategoryPanel {
                title: format!("{}, G = {}, reinit {}", g.1, g.3, g.4),
                x_labels: dts.iter().map(|&d| short(d)).collect(),
                y_labels: vs.iter().map(|&v| short(v)).collect(),
                values,
                marks,
            });
        }
        let t_end = rows.first().map_or(f64::NAN, |row| num(row, "t_end"));
        let name = format!("{stem}-{scene}-L{level}.svg");
        save(
            dir,
            name,
            category_map_svg(
                &format!("{scene}, level {level}: time reached (T = {t_end})"),
                ("Δt", "v_wall"),
                &panels,
                formulations.len().clamp(1, 4),
                ("failed at t = 0", "failed at T/2", "ran to T"),
            ),
            format!(
                "Stability map of {scene} at level {level}: the time each cell reached over Δt × v_wall (light green: ran to T = {t_end}; the text: the failed check and its time)"
            ),
            &mut out,
        )?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::suites::stability_map::{result_of, Cell, CellRow};

    fn row(v: f64, dt: f64, t: f64, reason: &str) -> CellRow {
        CellRow {
            cell: Cell {
                scene: "cylinder-shear".into(),
                dt,
                shear_modulus: 4.0,
                v_wall: v,
                level: 3,
                formulation: "thesis".into(),
                reinit: "none".into(),
                t_end: 12.0,
                check_every: 1,
            },
            t_reached: t,
            failure: if reason.is_empty() {
                String::new()
            } else {
                format!("{reason}: …")
            },
            reason: reason.into(),
            wall_s: 1.0,
            steps: 10,
            ndof: 100,
            max_area_change_pct: 0.1,
            grad_phi_min: 1.0,
            grad_phi_max: 1.0,
        }
    }

    #[test]
    fn the_frontier_names_the_largest_speed_and_step_and_the_next_failures() {
        let r = result_of(&[
            row(0.5, 0.1, 12.0, ""),
            row(0.5, 0.2, 12.0, ""),
            row(0.5, 0.4, 3.2, "area"),
            row(1.0, 0.1, 12.0, ""),
            row(1.0, 0.2, 5.0, "newton"),
            row(1.0, 0.4, 0.4, "area"),
            row(2.0, 0.1, 1.5, "grad-phi"),
            row(2.0, 0.2, 0.8, "area"),
            row(2.0, 0.4, 0.4, "area"),
        ]);
        let rows: Vec<&Row> = r.rows.iter().collect();
        let [v, dt, next_dt, next_v] = frontier(&rows);
        assert_eq!((v.as_str(), dt.as_str()), ("1", "0.1"));
        assert_eq!(next_dt, "Δt = 0.2: t = 5.00 (newton)");
        assert_eq!(next_v, "v_wall = 2, Δt = 0.1: t = 1.50 (grad-phi)");
        let md = markdown(&r);
        assert!(
            md.contains("| cylinder-shear | thesis | 3 | 4 | none | 1 | 0.1 |"),
            "{md}"
        );
        let dir = std::env::temp_dir().join(format!("eulerfsi-map-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = heat_maps(&r, &dir, "stability-map").unwrap();
        assert_eq!(files.len(), 1);
        let svg = std::fs::read_to_string(dir.join(&files[0].file_name)).unwrap();
        assert!(svg.contains("ran to T") && svg.contains("newton 5.0"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
