//! The verification and benchmark harness of eulerfsi: the suites, the report writer,
//! the comparison of two runs, and the `eulerfsi` binary.
//!
//! * [`results`]: the `SuiteResult` JSON and its conventions ([`conventions`] reads them);
//! * [`convergence`]: groups of rows and observed rates;
//! * [`report`]: the report directory (README.md, SVG plots from [`plots`], results/*.json);
//! * [`compare`]: two runs against each other (accuracy may fail, timings never do);
//! * [`mod@format`]: number formatting of the Markdown tables.

pub mod cli;
pub mod compare;
pub mod conventions;
pub mod convergence;
pub mod format;
pub mod particle_plots;
pub mod plots;
pub mod report;
pub mod results;
pub mod scene;
pub mod suites;

use results::SuiteResult;
use serde_json::Value;

/// A plain-text table of a suite's rows for the terminal (the report has the rich one).
pub fn text_table(r: &SuiteResult) -> String {
    let mut cols: Vec<String> = Vec::new();
    for row in &r.rows {
        for (k, v) in row {
            if !k.ends_with("_samples") && !v.is_array() && !cols.contains(k) {
                cols.push(k.clone());
            }
        }
    }
    let fmt = |v: Option<&Value>| match v {
        Some(Value::Number(n)) if n.is_u64() || n.is_i64() => n.to_string(),
        Some(Value::Number(n)) => format!("{:.3e}", n.as_f64().unwrap_or(f64::NAN)),
        Some(Value::String(s)) => s.clone(),
        Some(other) => other.to_string(),
        None => "-".into(),
    };
    let cells: Vec<Vec<String>> = r
        .rows
        .iter()
        .map(|row| cols.iter().map(|c| fmt(row.get(c))).collect())
        .collect();
    let widths: Vec<usize> = cols
        .iter()
        .enumerate()
        .map(|(i, c)| {
            cells
                .iter()
                .map(|r| r[i].len())
                .chain([c.len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut s = format!("# {}\n", r.suite);
    let line = |items: Vec<&str>| {
        items
            .iter()
            .zip(&widths)
            .map(|(t, w)| format!("{t:>w$}"))
            .collect::<Vec<_>>()
            .join("  ")
    };
    s += &line(cols.iter().map(|c| c.as_str()).collect());
    s.push('\n');
    for row in &cells {
        s += &line(row.iter().map(|c| c.as_str()).collect());
        s.push('\n');
    }
    for (k, v) in &r.summary {
        s += &format!("{k} = {v}\n");
    }
    s
}

/// Summary entries that violate their floor (`<key>_floor`) or ceiling (`<key>_ceiling`).
pub fn failed_floors(r: &SuiteResult) -> Vec<String> {
    let mut out = Vec::new();
    for (k, v) in &r.summary {
        let Some(x) = v.as_f64() else { continue };
        if let Some(f) = r.summary.get(&format!("{k}_floor")).and_then(Value::as_f64) {
            if x.is_nan() || x < f {
                out.push(format!("{}: {k} = {x:.3} below its floor {f}", r.suite));
            }
        }
        if let Some(c) = r
            .summary
            .get(&format!("{k}_ceiling"))
            .and_then(Value::as_f64)
        {
            if x.is_nan() || x > c {
                out.push(format!(
                    "{}: {k} = {x:.3e} above its ceiling {c:e}",
                    r.suite
                ));
            }
        }
    }
    out
}
