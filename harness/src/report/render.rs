//! The report directory from results: `README.md`, the SVG plots and the raw results.
//!
//! The page follows the convergence tables of the deal.II tutorials (step-22, step-57) and
//! Basilisk's test-case pages: one section per suite with its setup text, a table per group
//! with the observed rate between consecutive levels next to every error column, the
//! summary rates against their floors, and the plots. Rates are printed because they, not
//! the errors, are what the theory predicts and what a reader checks first.
//!
//! ```text
//! out_dir/
//!   README.md               header, overview, one section per suite, baseline comparison
//!   plots/<suite>-*.svg      the convergence plots and the suite's own figures
//!   results/<suite>.json    the SuiteResults, so that the directory can be compared later
//! ```

use std::io;
use std::path::Path;

use serde_json::Value;

use super::info::RunInfo;
use crate::compare::{compare, Comparison, Tolerances};
use crate::conventions::{samples, spread, SAMPLES_SUFFIX};
use crate::convergence::{consecutive_rates, error_column_of_rate_key, groups};
use crate::format::{self, Kind, MISSING};
use crate::plots::loglog::convergence_plots;
use crate::plots::PlotFile;
use crate::results::SuiteResult;
use crate::suites;

/// Writes `out_dir/README.md`, `out_dir/plots/*.svg` and `out_dir/results/*.json`, with
/// the comparison against `baseline` (default [`Tolerances`]) if one is given.
pub fn write_report(
    results: &[SuiteResult],
    baseline: Option<&[SuiteResult]>,
    out_dir: &Path,
    info: &RunInfo,
) -> io::Result<()> {
    write_report_with(results, baseline, out_dir, info, &Tolerances::default())
}

/// [`write_report`] with explicit tolerances for the baseline comparison.
///
/// Stale `results/*.json` from an earlier report in the same directory are removed first:
/// the directory is later read back as "this run", and a suite that was not run this time
/// must not reappear in it.
pub fn write_report_with(
    results: &[SuiteResult],
    baseline: Option<&[SuiteResult]>,
    out_dir: &Path,
    info: &RunInfo,
    tol: &Tolerances,
) -> io::Result<()> {
    let results_dir = out_dir.join("results");
    let plots_dir = out_dir.join("plots");
    std::fs::create_dir_all(&results_dir)?;
    std::fs::create_dir_all(&plots_dir)?;
    for entry in std::fs::read_dir(&results_dir)? {
        let p = entry?.path();
        if p.is_file() && p.extension().is_some_and(|e| e == "json") {
            std::fs::remove_file(&p)?;
        }
    }
    let stems = unique_stems(results);
    let mut sections = Vec::new();
    for (r, stem) in results.iter().zip(&stems) {
        let mut stored = r.clone();
        info.stamp(&mut stored);
        std::fs::write(
            results_dir.join(format!("{stem}.json")),
            stored.to_json_pretty() + "\n",
        )?;
        // a registered suite draws its own figures; another result (a companion such as
        // speed-vs-ngsolve, or one read from disk) gets the convergence plots
        let plots = match suites::by_name(&r.suite) {
            Some(suite) => suite.plots(r, &plots_dir, stem)?,
            None => convergence_plots(r, &plots_dir, stem)?,
        };
        sections.push(suite_section(r, &plots, info));
    }
    let comparison = baseline.map(|b| compare(b, results, tol));
    let md = readme(results, &sections, comparison.as_ref(), baseline, info);
    std::fs::write(out_dir.join("README.md"), md)
}

/// File-name stems: the suite name with anything but `[A-Za-z0-9_-]` replaced, made unique.
fn unique_stems(results: &[SuiteResult]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in results {
        let base: String = r
            .suite
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '-'
                }
            })
            .collect();
        let base = if base.is_empty() {
            "suite".to_string()
        } else {
            base
        };
        let mut stem = base.clone();
        let mut k = 2;
        while out.contains(&stem) {
            stem = format!("{base}-{k}");
            k += 1;
        }
        out.push(stem);
    }
    out
}

fn readme(
    results: &[SuiteResult],
    sections: &[String],
    comparison: Option<&Comparison>,
    baseline: Option<&[SuiteResult]>,
    info: &RunInfo,
) -> String {
    let mut md = String::from("# eulerfsi verification report\n\n");
    let or_unknown = |s: &Option<String>| s.clone().unwrap_or_else(|| "unknown".to_string());
    md.push_str("| | |\n|---|---|\n");
    md.push_str(&format!("| Date | {} |\n", or_unknown(&info.date)));
    md.push_str(&format!("| Commit | `{}` |\n", info.commit_text()));
    md.push_str(&format!(
        "| Machine | {} |\n",
        format::escape(&info.machine())
    ));
    md.push_str(&format!(
        "| Compiler | {} |\n",
        format::escape(&or_unknown(&info.rustc))
    ));
    md.push_str(&format!(
        "| Build | {} |\n\n",
        format::escape(&or_unknown(&info.build))
    ));
    if info
        .build
        .as_deref()
        .is_some_and(|b| b.starts_with("opt-level 0"))
    {
        md.push_str("⚠ Unoptimised build: the timings below are not representative.\n\n");
    }
    for note in &info.notes {
        md.push_str(&format!("- {}\n", umfpack_note(note, results)));
    }
    if !info.notes.is_empty() {
        md.push('\n');
    }

    md.push_str("## Overview\n\n");
    md.push_str(
        "*Targets*: the suite's own floors and ceilings (rates, errors, bounds) on this run, \
         met or not. *Regressions*: this run against the baseline (errors that grew, rates \
         below their floors); \"none\" says nothing about how good a figure is, only that it \
         did not get worse. Times are never judged.\n\n",
    );
    md.push_str("| Suite | Rows | Targets (floors, ceilings) |");
    if comparison.is_some() {
        md.push_str(" Regressions against the baseline |");
    }
    md.push_str("\n|---|---|---|");
    if comparison.is_some() {
        md.push_str("---|");
    }
    md.push('\n');
    let regressions = comparison.map(Comparison::regressions).unwrap_or_default();
    for r in results {
        md.push_str(&format!(
            "| {} (`{}`) | {} | {} |",
            format::escape(&r.title()),
            r.suite,
            r.rows.len(),
            targets_cell(r)
        ));
        if let Some(c) = comparison {
            let cell = if !c.suites.iter().any(|s| s.suite == r.suite) {
                "not in baseline".to_string()
            } else {
                match regressions.iter().filter(|x| x.suite == r.suite).count() {
                    0 => "none".to_string(),
                    n => format!("✘ {n} regression{}", if n == 1 { "" } else { "s" }),
                }
            };
            md.push_str(&format!(" {cell} |"));
        }
        md.push('\n');
    }
    md.push('\n');

    for s in sections {
        md.push_str(s);
    }

    if let Some(c) = comparison {
        md.push_str("## Against the committed baseline\n\n");
        let commits: Vec<String> = baseline
            .unwrap_or_default()
            .iter()
            .filter_map(|r| r.meta_text("commit"))
            .fold(Vec::new(), |mut v, c| {
                if !v.contains(&c) {
                    v.push(c);
                }
                v
            });
        if !commits.is_empty() {
            md.push_str(&format!(
                "Baseline commit{}: {}.\n\n",
                if commits.len() == 1 { "" } else { "s" },
                commits
                    .iter()
                    .map(|c| format!("`{c}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        md.push_str(&c.to_markdown());
    }
    md
}

/// A summary entry's bound: `<key>_floor` (the value must be ≥ it) or `<key>_ceiling`
/// (≤ it), the same pair `failed_floors` judges.
fn bound_of(r: &SuiteResult, k: &str) -> Option<(f64, bool)> {
    let get = |suffix: &str| {
        r.summary
            .get(&format!("{k}_{suffix}"))
            .and_then(Value::as_f64)
    };
    get("floor")
        .map(|f| (f, true))
        .or_else(|| get("ceiling").map(|c| (c, false)))
}

/// Whether `v` keeps its bound (NaN never does).
fn bound_met(v: f64, (b, is_floor): (f64, bool)) -> bool {
    v.is_finite() && if is_floor { v >= b } else { v <= b }
}

/// "Stored results of commit `X` (date), not run by this report.", when the result comes
/// from another commit than the report's (a `--from` re-render, a `--with` merge).
fn provenance(r: &SuiteResult, info: &RunInfo) -> Option<String> {
    let commit = r.meta_text("commit")?;
    info.commit.as_ref()?;
    (commit != info.commit_text()).then(|| {
        format!(
            "**Stored results of commit `{}`{}, not run by this report.**",
            format::escape(&commit),
            r.meta_text("date")
                .map_or(String::new(), |d| format!(" ({})", format::escape(&d)))
        )
    })
}

/// A header note that says UMFPACK is not built in this binary, with where the UMFPACK
/// figures of the report come from when there are some (stored results of a build that had
/// it), so that the header and the LU section do not contradict each other.
fn umfpack_note(note: &str, results: &[SuiteResult]) -> String {
    if !note.contains("UMFPACK is not built") && !note.contains("UMFPACK not built") {
        return note.to_string();
    }
    let with_umfpack = results.iter().find(|r| {
        r.rows.iter().any(|row| {
            row.iter()
                .any(|(k, v)| k.starts_with("umfpack_") && v.is_number())
        })
    });
    match with_umfpack {
        Some(r) => format!(
            "{note} The UMFPACK figures below (`{}`) are stored results of commit `{}`{}, \
             a build with UMFPACK; this binary did not measure them.",
            r.suite,
            r.meta_text("commit").unwrap_or_else(|| "unknown".into()),
            r.meta_text("date")
                .map_or(String::new(), |d| format!(", {d}"))
        ),
        None => note.to_string(),
    }
}

/// The overview's verdict on a suite's own targets: `✔ met 3/3`, `✘ met 1/2: rate_p_l2`,
/// or `none` (nothing of the suite is judged).
fn targets_cell(r: &SuiteResult) -> String {
    let (met, total) = floors_met(r);
    if total == 0 {
        return "none".to_string();
    }
    if met == total {
        return format!("✔ met {met}/{total}");
    }
    let missed: Vec<String> = summary_entries(r)
        .into_iter()
        .filter(|(k, v)| bound_of(r, k).is_some_and(|b| !bound_met(*v, b)))
        .map(|(k, _)| format!("`{k}`"))
        .collect();
    format!("✘ met {met}/{total}, not met: {}", missed.join(", "))
}

/// The summary entries that have a floor or a ceiling: (met, total).
fn floors_met(r: &SuiteResult) -> (usize, usize) {
    let mut met = 0;
    let mut total = 0;
    for (k, v) in summary_entries(r) {
        if let Some(bound) = bound_of(r, &k) {
            total += 1;
            if bound_met(v, bound) {
                met += 1;
            }
        }
    }
    (met, total)
}

/// Numeric (or `null`) summary entries that are not bounds.
fn summary_entries(r: &SuiteResult) -> Vec<(String, f64)> {
    r.summary
        .iter()
        .filter(|(k, v)| {
            !k.ends_with("_floor") && !k.ends_with("_ceiling") && (v.is_number() || v.is_null())
        })
        .map(|(k, v)| (k.clone(), v.as_f64().unwrap_or(f64::NAN)))
        .collect()
}

fn suite_section(r: &SuiteResult, plots: &[PlotFile], info: &RunInfo) -> String {
    let mut md = format!("## {}\n\n", format::escape(&r.title()));
    let mut line = vec![format!("Suite `{}`", r.suite)];
    for key in ["commit", "machine", "date"] {
        if let Some(v) = r.meta_text(key) {
            line.push(format!("{key} {}", format::escape(&v)));
        }
    }
    md.push_str(&line.join(" · "));
    md.push('.');
    if let Some(note) = provenance(r, info) {
        md.push(' ');
        md.push_str(&note);
    }
    md.push_str("\n\n");
    if let Some(d) = r.description() {
        md.push_str(d.trim());
        md.push_str("\n\n");
    }
    let slopes = r.expected_slopes();
    if !slopes.is_empty() {
        let h = r.h_column().unwrap_or_else(|| "h".to_string());
        md.push_str(&format!(
            "Expected: {}.\n\n",
            slopes
                .iter()
                .map(|(c, s)| format!("`{c}` ~ {h}^{s}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if r.rows.is_empty() {
        md.push_str("*No rows.*\n\n");
    } else if let Some(table) = suites::by_name(&r.suite).and_then(|s| s.markdown(r)) {
        md.push_str(&table);
        if let Some(note) = timing_note(r) {
            md.push_str(&note);
        }
    } else {
        md.push_str(&tables(r, 3, true));
        if let Some(note) = timing_note(r) {
            md.push_str(&note);
        }
    }
    md.push_str(&summary_table(r));
    md.push_str(&interval_table(r));
    for p in plots {
        md.push_str(&format!(
            "![{}](plots/{})\n",
            format::escape(&p.caption),
            p.file_name
        ));
    }
    if !plots.is_empty() {
        md.push('\n');
    }
    md
}

/// What `eulerfsi verify` prints: the suite's tables as the report shows them (keys and
/// level first, every error followed by its rate, then the times), the timing note, the
/// summary with its bound and ✔/✘, and the interval table; the Markdown tables aligned for
/// a terminal ([`format::align_tables`]). The JSON of `--json` is not affected.
pub fn terminal_text(r: &SuiteResult) -> String {
    let mut md = format!("# {} (`{}`)\n\n", r.title(), r.suite);
    if r.rows.is_empty() {
        md.push_str("*No rows.*\n\n");
    } else {
        match suites::by_name(&r.suite).and_then(|s| s.markdown(r)) {
            Some(table) => md.push_str(&table),
            None => md.push_str(&tables(r, 3, true)),
        }
        if let Some(note) = timing_note(r) {
            md.push_str(&note);
        }
    }
    md.push_str(&summary_table(r));
    md.push_str(&interval_table(r));
    format::align_tables(md.trim_end()) + "\n"
}

/// Values of the finest row against `meta.intervals = {column: [lo, hi]}` (published
/// bounds, e.g. DFG 2D-2), one line per column; empty without intervals. With
/// `meta.peer = {label, values: {column: v}}` a column shows an independent computation's
/// value beside ours (for 2D-2, NGSolve P3/P2 measured here: `references/dfg-2d2.json`).
fn interval_table(r: &SuiteResult) -> String {
    let Some(intervals) = r.meta.get("intervals").and_then(Value::as_object) else {
        return String::new();
    };
    let Some(last) = r.rows.last() else {
        return String::new();
    };
    let peer = r.meta.get("peer");
    let peer_values = peer
        .and_then(|p| p.get("values"))
        .and_then(Value::as_object);
    let mut md = match peer_values {
        Some(_) => {
            "| Value (finest row) | ours | peer | published interval | inside |\n|---|---|---|---|---|\n"
        }
        None => "| Value (finest row) | ours | published interval | inside |\n|---|---|---|---|\n",
    }
    .to_string();
    for (k, iv) in intervals {
        let (lo, hi) = (
            iv[0].as_f64().unwrap_or(f64::NAN),
            iv[1].as_f64().unwrap_or(f64::NAN),
        );
        // the peer's value on the column's first line only: it has no Δt → 0 of ours
        let line = |label: String, v: f64, peer: Option<&str>| {
            let inside = if v >= lo && v <= hi { "✔" } else { "✘" };
            let peer = peer.map(|p| format!(" {p} |")).unwrap_or_default();
            format!(
                "| {label} | {} |{peer} [{}, {}] | {inside} |\n",
                format::sig(v, 5),
                format::sig(lo, 4),
                format::sig(hi, 4)
            )
        };
        let peer_cell = peer_values.map(|pv| {
            pv.get(k)
                .and_then(Value::as_f64)
                .map_or(String::new(), |p| format::sig(p, 5))
        });
        let v = last.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
        md.push_str(&line(format!("`{k}`"), v, peer_cell.as_deref()));
        // the Δt → 0 extrapolation of the finest level, where the suite gives one
        if let Some(v0) = r.summary.get(&format!("{k}_dt0")).and_then(Value::as_f64) {
            let blank = peer_cell.as_ref().map(|_| "");
            md.push_str(&line(format!("`{k}`, Δt → 0"), v0, blank));
        }
    }
    if let Some(label) = peer.and_then(|p| p.get("label")).and_then(Value::as_str) {
        md.push_str(&format!("\nPeer: {}.\n", format::escape(label)));
    }
    md.push('\n');
    md
}

/// "Times are medians of 5 repeats; the repeats spread by up to ±12 % around the median."
fn timing_note(r: &SuiteResult) -> Option<String> {
    let times = r.time_columns();
    let mut n = 0;
    let mut worst: f64 = 0.0;
    for row in &r.rows {
        for t in &times {
            if let Some(s) = samples(row, t) {
                n = n.max(s.len());
            }
            if let Some((lo, hi)) = spread(row, t) {
                worst = worst.max(lo.abs()).max(hi.abs());
            }
        }
    }
    (n > 1).then(|| {
        format!(
            "Times are medians of {n} repeats; the repeats lie within ±{:.0} % of the median.\n\n",
            worst * 100.0
        )
    })
}

fn summary_table(r: &SuiteResult) -> String {
    let entries = summary_entries(r);
    if entries.is_empty() {
        return String::new();
    }
    let errors = r.error_columns();
    let mut md =
        String::from("| Summary | observed | expected | bound | |\n|---|---|---|---|---|\n");
    for (k, v) in entries {
        // `rate_u_l2_be` → `expected_slopes.u_l2_be`, else `expected_slopes.u_l2`.
        let expected = error_column_of_rate_key(&k, &errors)
            .and_then(|c| {
                let group = k["rate_".len() + c.len()..].trim_start_matches('_');
                (!group.is_empty())
                    .then(|| r.expected_slope(&format!("{c}_{group}")))
                    .flatten()
                    .or_else(|| r.expected_slope(c))
            })
            .map_or(MISSING.to_string(), |s| format::sig(s, 3));
        let bound = bound_of(r, &k);
        let status = match bound {
            None => "",
            Some(b) if bound_met(v, b) => "✔",
            Some(_) => "✘",
        };
        md.push_str(&format!(
            "| `{k}` | {} | {expected} | {} | {status} |\n",
            format::sig(v, 3),
            bound.map_or(MISSING.to_string(), |(b, is_floor)| format!(
                "{} {}",
                if is_floor { "≥" } else { "≤" },
                format::sig(b, 3)
            )),
        ));
    }
    md.push('\n');
    md
}

/// The convergence table(s) of a suite, numbers rounded to `sig_digits` significant digits,
/// without timing columns (nor any column the meta does not declare), so that the output
/// depends only on the computed errors: fit for an insta snapshot.
///
/// With `meta.h_column`: one table per group (a bold `**<group column> = <value>**` line
/// before each when grouped), rows coarse → fine, columns: the key columns (but the group
/// column), h, then every error column followed by its observed rate against the previous
/// row. Without an h column: one plain table of the key and error columns.
pub fn convergence_table_markdown(result: &SuiteResult, sig_digits: usize) -> String {
    tables(result, sig_digits, false)
}

/// The tables of a suite; `full` adds the undeclared columns (dofs, iterations, ...) and the
/// times, as in the report.
fn tables(r: &SuiteResult, sig: usize, full: bool) -> String {
    let present = |c: &String| r.rows.iter().any(|row| row.contains_key(c));
    let errors: Vec<String> = r.error_columns().into_iter().filter(present).collect();
    let times: Vec<String> = if full {
        r.time_columns().into_iter().filter(present).collect()
    } else {
        Vec::new()
    };
    let group = r.group_column();
    let h = r.h_column().filter(present);
    let keys: Vec<String> = r
        .key_columns()
        .into_iter()
        .filter(|k| Some(k) != group.as_ref() && Some(k) != h.as_ref() && present(k))
        .collect();
    let is_scalar = |c: &String| {
        r.rows
            .iter()
            .all(|row| !matches!(row.get(c), Some(Value::Array(_)) | Some(Value::Object(_))))
    };
    // the variant columns are named in each group's heading instead
    let variants: Vec<String> = r.variant_columns().into_iter().map(|(c, _)| c).collect();
    let extras: Vec<String> = if full {
        r.columns()
            .into_iter()
            .filter(|c| {
                !keys.contains(c)
                    && !variants.contains(c)
                    && Some(c) != group.as_ref()
                    && Some(c) != h.as_ref()
                    && !errors.contains(c)
                    && !times.contains(c)
                    && !r.time_columns().contains(c)
                    && !c.ends_with(SAMPLES_SUFFIX)
                    && is_scalar(c)
            })
            .collect()
    } else {
        Vec::new()
    };

    let Some(h) = h else {
        // A plain table: the columns as they come, keys first.
        let mut cols: Vec<(String, Kind)> =
            keys.iter().map(|k| (k.clone(), Kind::Plain(sig))).collect();
        if let Some(g) = group.as_ref().filter(|g| present(g)) {
            cols.insert(0, (g.clone(), Kind::Plain(sig)));
        }
        for c in r.columns() {
            if cols.iter().any(|(x, _)| *x == c) {
                continue;
            }
            if errors.contains(&c) {
                cols.push((c, Kind::Error(sig)));
            } else if times.contains(&c) {
                cols.push((c, Kind::Time));
            } else if extras.contains(&c) {
                cols.push((c, Kind::Plain(4)));
            }
        }
        let mut md = header_of(r, &cols.iter().map(|(c, _)| c.as_str()).collect::<Vec<_>>());
        for row in &r.rows {
            md.push('|');
            for (c, kind) in &cols {
                md.push_str(&format!(" {} |", format::cell(row.get(c), *kind)));
            }
            md.push('\n');
        }
        md.push('\n');
        return md;
    };

    // Extra columns named `*_s` are times too (a breakdown of the declared ones): they go
    // after the declared times, formatted as times.
    let (time_extras, extras): (Vec<String>, Vec<String>) =
        extras.into_iter().partition(|c| c.ends_with("_s"));
    let mut md = String::new();
    for g in groups(r) {
        let mut heading: Vec<String> = Vec::new();
        if let Some(gc) = &group {
            // the group column's own value (the name without the variants' suffix)
            let value = g
                .rows
                .first()
                .and_then(|row| row.get(gc))
                .map_or("?".to_string(), crate::conventions::key_text);
            heading.push(format!(
                "{} = {}",
                format::escape(gc),
                format::escape(&value)
            ));
        }
        for (c, v) in &g.variants {
            heading.push(format!("{} = {}", format::escape(c), format::escape(v)));
        }
        if !heading.is_empty() {
            md.push_str(&format!("**{}**\n\n", heading.join(", ")));
        }
        let mut head: Vec<&str> = keys.iter().map(String::as_str).collect();
        head.push(&h);
        head.extend(extras.iter().map(String::as_str));
        for e in &errors {
            head.push(e);
            head.push("rate");
        }
        head.extend(times.iter().map(String::as_str));
        head.extend(time_extras.iter().map(String::as_str));
        md.push_str(&header_of(r, &head));
        let rates: Vec<Vec<Option<f64>>> = errors
            .iter()
            .map(|e| consecutive_rates(&g.rows, &h, e))
            .collect();
        for (i, row) in g.rows.iter().enumerate() {
            md.push('|');
            for k in &keys {
                md.push_str(&format!(
                    " {} |",
                    format::cell(row.get(k), Kind::Plain(sig))
                ));
            }
            md.push_str(&format!(
                " {} |",
                format::cell(row.get(&h), Kind::Plain(sig))
            ));
            for x in &extras {
                md.push_str(&format!(" {} |", format::cell(row.get(x), Kind::Plain(4))));
            }
            for (e, rate) in errors.iter().zip(&rates) {
                md.push_str(&format!(
                    " {} | {} |",
                    format::cell(row.get(e), Kind::Error(sig)),
                    rate[i].map_or(MISSING.to_string(), |x| format::sig(x, sig))
                ));
            }
            for t in times.iter().chain(&time_extras) {
                md.push_str(&format!(" {} |", format::cell(row.get(t), Kind::Time)));
            }
            md.push('\n');
        }
        md.push('\n');
    }
    md
}

/// [`header`] with the column names of `meta.column_labels = {column: label}` (e.g. where
/// a peer's figures come from), the others as they are.
fn header_of(r: &SuiteResult, cols: &[&str]) -> String {
    let labels = r.meta.get("column_labels").and_then(Value::as_object);
    let named: Vec<String> = cols
        .iter()
        .map(|c| {
            labels
                .and_then(|l| l.get(*c))
                .and_then(Value::as_str)
                .map_or(c.to_string(), str::to_string)
        })
        .collect();
    header(&named.iter().map(String::as_str).collect::<Vec<_>>())
}

fn header(cols: &[&str]) -> String {
    let names: Vec<String> = cols.iter().map(|c| format::escape(c)).collect();
    format!(
        "| {} |\n|{}\n",
        names.join(" | "),
        "---|".repeat(cols.len().max(1))
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn mms() -> SuiteResult {
        let mut r = SuiteResult::new("mms-stokes");
        r.meta = json!({
            "title": "MMS, Stokes",
            "description": "Exact u = curl ψ on [0,1]²; expected h³ / h² / h².",
            "key_columns": ["mesh", "level"],
            "error_columns": ["u_l2", "p_l2"], "time_columns": ["assemble_s", "solve_s"],
            "h_column": "h", "group_column": "mesh",
            "expected_slopes": {"u_l2": 3, "p_l2": 2}
        })
        .as_object()
        .unwrap()
        .clone();
        for mesh in ["uniform", "distorted"] {
            let c = if mesh == "uniform" { 1.0 } else { 1.7 };
            for l in 2..5 {
                let h = 0.5f64.powi(l);
                let t = 1e-3 * 4f64.powi(l);
                let row = json!({"mesh": mesh, "level": l, "h": h, "dofs": 100 * 4i64.pow(l as u32),
                    "u_l2": c * 0.123456 * h.powi(3), "p_l2": c * 0.0456789 * h * h,
                    "assemble_s": t, "assemble_s_samples": [0.9 * t, t, 1.2 * t],
                    "solve_s": 2.0 * t});
                r.rows.push(row.as_object().unwrap().clone());
            }
        }
        r.summary = json!({"rate_u_l2_uniform": 3.0, "rate_u_l2_uniform_floor": 2.85,
                           "rate_p_l2_uniform": 1.7, "rate_p_l2_uniform_floor": 1.85})
        .as_object()
        .unwrap()
        .clone();
        r
    }

    fn lu() -> SuiteResult {
        let mut r = SuiteResult::new("lu-crosscheck");
        r.meta = json!({"key_columns": ["level"], "error_columns": ["diff_rel"],
                        "time_columns": ["faer_s", "umfpack_s"]})
        .as_object()
        .unwrap()
        .clone();
        for l in 2..4 {
            let row = json!({"level": l, "n": 1000 * l, "diff_rel": 1.23456e-15 * l as f64,
                             "faer_s": 0.0123 * l as f64, "umfpack_s": 0.5 * l as f64});
            r.rows.push(row.as_object().unwrap().clone());
        }
        r.summary = json!({"max_rel_diff": 3.7e-15, "max_rel_diff_ceiling": 1e-10})
            .as_object()
            .unwrap()
            .clone();
        r
    }

    #[test]
    fn stored_umfpack_figures_and_stored_results_say_where_they_come_from() {
        let mut lu = lu();
        lu.rows[0].insert("umfpack_factor_s".into(), json!(0.1));
        lu.meta.insert("commit".into(), json!("fb2ce38"));
        lu.meta.insert("date".into(), json!("2026-12-13 15:04 UTC"));
        let note = umfpack_note("UMFPACK is not built in this binary.", &[mms(), lu.clone()]);
        assert!(
            note.contains("stored results of commit `fb2ce38`, 2026-12-13 15:04 UTC"),
            "{note}"
        );
        assert_eq!(
            umfpack_note("UMFPACK is not built in this binary.", &[mms()]),
            "UMFPACK is not built in this binary."
        );
        let info = RunInfo {
            commit: Some("abc1234".into()),
            ..RunInfo::default()
        };
        let p = provenance(&lu, &info).unwrap();
        assert!(
            p.contains("Stored results of commit `fb2ce38`")
                && p.contains("not run by this report"),
            "{p}"
        );
        let same = RunInfo {
            commit: Some("fb2ce38".into()),
            ..RunInfo::default()
        };
        assert!(provenance(&lu, &same).is_none());
    }

    #[test]
    fn overview_says_what_it_judges() {
        let dir = std::env::temp_dir().join(format!("eulerfsi-overview-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let results = vec![mms(), lu()];
        write_report(&results, Some(&results), &dir, &RunInfo::default()).unwrap();
        let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
        assert!(
            readme.contains(
                "| Suite | Rows | Targets (floors, ceilings) | Regressions against the baseline |"
            ),
            "{readme}"
        );
        // no bare ✔ in the regression column: it says "none"
        let lu_line = readme
            .lines()
            .find(|l| l.contains("(`lu-crosscheck`)"))
            .unwrap();
        assert!(lu_line.ends_with("| ✔ met 1/1 | none |"), "{lu_line}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn terminal_text_is_the_reports_table() {
        let text = terminal_text(&mms());
        let lines: Vec<&str> = text.lines().collect();
        let head = lines
            .iter()
            .find(|l| l.starts_with("| level"))
            .expect("a table with the level first");
        let cols: Vec<&str> = head
            .split('|')
            .map(str::trim)
            .filter(|c| !c.is_empty())
            .collect();
        assert_eq!(
            cols,
            [
                "level",
                "h",
                "dofs",
                "u_l2",
                "rate",
                "p_l2",
                "rate",
                "assemble_s",
                "solve_s"
            ]
        );
        // the errors with 3 significant digits and their rates, times with units
        assert!(
            text.contains("| 2.41e-04 |") && text.contains("| 3.00 "),
            "{text}"
        );
        assert!(text.contains(" ms "), "{text}");
        // the summary with its bound and verdict, no raw floats, no `_floor` lines
        let summary = lines
            .iter()
            .find(|l| l.contains("`rate_p_l2_uniform`"))
            .unwrap();
        assert!(
            summary.contains("≥ 1.85") && summary.contains('✘'),
            "{summary}"
        );
        assert!(
            !text.contains("_floor") && !text.contains("1.8500000"),
            "{text}"
        );
        // aligned: every line of a table has the same width
        let table: Vec<&&str> = lines
            .iter()
            .filter(|l| l.starts_with("| Summary") || l.contains("`rate_"))
            .collect();
        let w = table[0].chars().count();
        assert!(table.iter().all(|l| l.chars().count() == w), "{table:?}");
    }

    #[test]
    fn convergence_table_is_stable_and_rounded() {
        let r = mms();
        let md = convergence_table_markdown(&r, 3);
        let expected = "\
**mesh = uniform**

| level | h | u_l2 | rate | p_l2 | rate |
|---|---|---|---|---|---|
| 2 | 0.250 | 1.93e-03 | — | 2.85e-03 | — |
| 3 | 0.125 | 2.41e-04 | 3.00 | 7.14e-04 | 2.00 |
| 4 | 0.0625 | 3.01e-05 | 3.00 | 1.78e-04 | 2.00 |

**mesh = distorted**

| level | h | u_l2 | rate | p_l2 | rate |
|---|---|---|---|---|---|
| 2 | 0.250 | 3.28e-03 | — | 4.85e-03 | — |
| 3 | 0.125 | 4.10e-04 | 3.00 | 1.21e-03 | 2.00 |
| 4 | 0.0625 | 5.12e-05 | 3.00 | 3.03e-04 | 2.00 |

";
        assert_eq!(md, expected);
        assert_eq!(convergence_table_markdown(&r, 3), md);
        let md2 = convergence_table_markdown(&r, 2);
        // 0.125 is an exact tie: Rust rounds it to even.
        assert!(
            md2.contains("| 3 | 0.12 | 2.4e-04 | 3.0 | 7.1e-04 | 2.0 |"),
            "{md2}"
        );
        // No timing columns, no undeclared columns.
        assert!(!md.contains("assemble") && !md.contains("dofs"));
    }

    #[test]
    fn plain_table_without_h() {
        let md = convergence_table_markdown(&lu(), 3);
        assert_eq!(
            md,
            "| level | diff_rel |\n|---|---|\n| 2 | 2.47e-15 |\n| 3 | 3.70e-15 |\n\n"
        );
        let full = tables(&lu(), 3, true);
        assert!(
            full.starts_with("| level | diff_rel | faer_s | n | umfpack_s |"),
            "{full}"
        );
        assert!(
            full.contains("| 2 | 2.47e-15 | 24.6 ms | 2000 | 1.00 s |"),
            "{full}"
        );
    }

    #[test]
    fn interval_table_with_and_without_peer() {
        let mut r = SuiteResult::new("dfg-2d2");
        r.meta = json!({"intervals": {"cl_max": [0.99, 1.01]}})
            .as_object()
            .unwrap()
            .clone();
        r.rows
            .push(json!({"cl_max": 0.98391}).as_object().unwrap().clone());
        r.summary = json!({"cl_max_dt0": 0.99123}).as_object().unwrap().clone();
        assert_eq!(
            interval_table(&r),
            "| Value (finest row) | ours | published interval | inside |\n|---|---|---|---|\n\
             | `cl_max` | 0.98391 | [0.9900, 1.010] | ✘ |\n\
             | `cl_max`, Δt → 0 | 0.99123 | [0.9900, 1.010] | ✔ |\n\n"
        );
        r.meta.insert(
            "peer".into(),
            json!({"label": "NGSolve P3|P2", "values": {"cl_max": 0.98597}}),
        );
        assert_eq!(
            interval_table(&r),
            "| Value (finest row) | ours | peer | published interval | inside |\n|---|---|---|---|---|\n\
             | `cl_max` | 0.98391 | 0.98597 | [0.9900, 1.010] | ✘ |\n\
             | `cl_max`, Δt → 0 | 0.99123 |  | [0.9900, 1.010] | ✔ |\n\
             \nPeer: NGSolve P3\\|P2.\n\n"
        );
    }

    #[test]
    fn report_directory() {
        let dir = std::env::temp_dir().join(format!("eulerfsi-report-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let results = vec![mms(), lu()];
        let mut base = results.clone();
        base[0].rows[5].insert("u_l2".into(), json!(1e-9));
        let info = RunInfo::collect().with_note("UMFPACK with reference BLAS");
        write_report(&results, Some(&base), &dir, &info).unwrap();
        let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
        for needle in [
            "# eulerfsi verification report",
            "| Machine |",
            "- UMFPACK with reference BLAS",
            "## MMS, Stokes",
            "Exact u = curl ψ",
            "**mesh = distorted**",
            "| level | h | dofs | u_l2 | rate | p_l2 | rate | assemble_s | solve_s |",
            "| `rate_p_l2_uniform` | 1.70 | 2.00 | ≥ 1.85 | ✘ |",
            "| `rate_u_l2_uniform` | 3.00 | 3.00 | ≥ 2.85 | ✔ |",
            "| `max_rel_diff` | 3.70e-15 | — | ≤ 1.00e-10 | ✔ |",
            "✔ met 1/1",
            "![MMS, Stokes: error against h](plots/mms-stokes-error-h.svg)",
            "Times are medians of 3 repeats",
            "## lu-crosscheck",
            "## Against the committed baseline",
            "✘ met 1/2, not met: `rate_p_l2_uniform`",
        ] {
            assert!(readme.contains(needle), "missing {needle:?} in\n{readme}");
        }
        // The error went from 1e-9 in the baseline to 5.12e-05: a regression (+ the rate
        // floor that the new run misses).
        assert!(readme.contains("✘ 2 regressions"), "{readme}");
        let svg = std::fs::read_to_string(dir.join("plots/mms-stokes-error-h.svg")).unwrap();
        assert!(svg.contains("<svg"));
        // no time is the whole cost of a row here: no error-against-cost chart
        assert!(!dir.join("plots/mms-stokes-error-time.svg").exists());
        assert!(!dir.join("plots/lu-crosscheck-error-h.svg").exists());
        // The directory reads back as a run, with the machine filled in.
        let back = crate::compare::load_results(&dir).unwrap();
        assert_eq!(back.len(), 2);
        assert!(back[1].meta_text("machine").is_some());
        // Written again with one suite: the stale JSON is gone.
        write_report(&results[..1], None, &dir, &RunInfo::default()).unwrap();
        assert_eq!(crate::compare::load_results(&dir).unwrap().len(), 1);
        let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
        assert!(!readme.contains("Against the committed baseline"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
