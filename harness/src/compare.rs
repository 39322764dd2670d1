//! The comparison of two runs (`eulerfsi compare BASE NEW`, and the "Against the committed
//! baseline" section of the report).
//!
//! Rows are matched by `meta.key_columns`. What can fail is accuracy only:
//!
//! * an error column that grew by more than [`Tolerances::rel_error_increase`] (2 % by
//!   default) — errors of a deterministic discretisation move only when the code changes,
//!   so a small tolerance separates "a different but equivalent summation order" from "a
//!   real loss of accuracy"; errors below [`Tolerances::abs_error_floor`] are round-off and
//!   ignored (a Q2 solution that is exact gives 1e-15 one day and 3e-15 the next);
//! * an error that became NaN/∞ (or `null`, which is how JSON stores NaN);
//! * an observed rate below its floor (`summary.<key>_floor`), which holds on every machine.
//!
//! Times are shown, never failed: the machines that run this are shared, and the same binary
//! varies between runs by more than its repeats spread (the report states the spread it
//! measured). So a time is summarised by the median of its repeats, and the
//! change of the median is printed beside the spread (min…max of the repeats, relative to
//! the median) of *both* runs: a change inside the spreads is noise.
//!
//! Rows, columns, rates or suites present in one run only are listed, not failed: adding a
//! level or a suite must not break the nightly comparison.

use std::collections::BTreeSet;
use std::fmt;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::conventions::{median_time, spread};
use crate::format::{self, MISSING};
use crate::results::{Row, SuiteResult};

/// Why results could not be loaded; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a suite result (JSON object, array of them, or a sequence): {source}", path.display())]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{}: no suite results found (expected a JSON file, or a report directory with results/*.json)", path.display())]
    NoResults { path: PathBuf },
}

/// Loads the results of one run from
/// * a JSON file holding one `SuiteResult`, an array of them, or several such values one
///   after the other (as `eulerfsi verify --json` prints them, e.g. one per line); or
/// * a report directory written by [`crate::report::write_report`]: its `results/*.json`
///   (a directory without `results/` is read as a directory of such JSON files).
///
/// Files of a directory are read in name order, so the result is deterministic.
pub fn load_results(path: &Path) -> Result<Vec<SuiteResult>, CompareError> {
    let io_err = |p: &Path| {
        let p = p.to_path_buf();
        move |source| CompareError::Io { path: p, source }
    };
    let meta = std::fs::metadata(path).map_err(io_err(path))?;
    if !meta.is_dir() {
        let out = load_file(path)?;
        return if out.is_empty() {
            Err(CompareError::NoResults {
                path: path.to_path_buf(),
            })
        } else {
            Ok(out)
        };
    }
    let dir = if path.join("results").is_dir() {
        path.join("results")
    } else {
        path.to_path_buf()
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(io_err(&dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in &files {
        out.extend(load_file(f)?);
    }
    if out.is_empty() {
        return Err(CompareError::NoResults {
            path: path.to_path_buf(),
        });
    }
    Ok(out)
}

fn load_file(path: &Path) -> Result<Vec<SuiteResult>, CompareError> {
    let text = std::fs::read_to_string(path).map_err(|source| CompareError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let json_err = |source| CompareError::Json {
        path: path.to_path_buf(),
        source,
    };
    let mut out = Vec::new();
    for value in serde_json::Deserializer::from_str(&text).into_iter::<Value>() {
        match value.map_err(json_err)? {
            Value::Array(items) => {
                for item in items {
                    out.push(serde_json::from_value(item).map_err(json_err)?);
                }
            }
            v @ Value::Object(_) => out.push(serde_json::from_value(v).map_err(json_err)?),
            _ => {
                return Err(json_err(<serde_json::Error as serde::de::Error>::custom(
                    "expected a suite result object or an array of them",
                )))
            }
        }
    }
    Ok(out)
}

/// What may change between two runs before it counts as a regression.
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerances {
    /// Allowed relative increase of an error column (0.02 = 2 %).
    pub rel_error_increase: f64,
    /// Errors at or below this are round-off and never a regression.
    pub abs_error_floor: f64,
    /// Check observed rates against their `_floor` entries in the summary.
    pub check_rate_floors: bool,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            rel_error_increase: 0.02,
            abs_error_floor: 1e-14,
            check_rate_floors: true,
        }
    }
}

/// The comparison of all suites of two runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub tolerances: Tolerances,
    /// Suites present in both runs, in the order of the new run.
    pub suites: Vec<SuiteComparison>,
    pub suites_only_in_base: Vec<String>,
    pub suites_only_in_new: Vec<String>,
}

/// One suite present in both runs.
#[derive(Debug, Clone, PartialEq)]
pub struct SuiteComparison {
    pub suite: String,
    pub title: String,
    /// Rows present in both runs, in the order of the new run.
    pub rows: Vec<RowComparison>,
    pub rows_only_in_base: Vec<String>,
    pub rows_only_in_new: Vec<String>,
    /// Every numeric summary entry (rates) of either run.
    pub rates: Vec<RateComparison>,
    /// Things worth knowing that are not failures (duplicate keys, columns in one run only).
    pub notes: Vec<String>,
}

/// One row (key) present in both runs.
#[derive(Debug, Clone, PartialEq)]
pub struct RowComparison {
    pub key: String,
    pub errors: Vec<ErrorChange>,
    pub times: Vec<TimeChange>,
}

/// An error column of one row. `None`: the column is absent; NaN: it is `null` or NaN.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorChange {
    pub column: String,
    pub base: Option<f64>,
    pub new: Option<f64>,
    pub status: ErrorStatus,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorStatus {
    /// Within tolerance (or smaller, or round-off level).
    Ok,
    /// Grew by more than the tolerance: a regression.
    Increased,
    /// Finite in the baseline, NaN/∞/null now: a regression.
    NotFinite,
    /// Present in one run only: listed, not failed.
    Missing,
}

impl ErrorChange {
    /// `(new − base) / base`, if both are finite and base is non-zero.
    pub fn relative_change(&self) -> Option<f64> {
        rel_change(self.base?, self.new?)
    }
}

/// A time column of one row: medians and the spreads of the repeats.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeChange {
    pub column: String,
    pub base: Option<f64>,
    pub new: Option<f64>,
    /// `(min/median − 1, max/median − 1)` of the baseline's repeats.
    pub base_spread: Option<(f64, f64)>,
    pub new_spread: Option<(f64, f64)>,
}

impl TimeChange {
    /// Change of the median, `(new − base) / base`.
    pub fn relative_change(&self) -> Option<f64> {
        rel_change(self.base?, self.new?)
    }

    /// Whether the change is no larger than the wider of the two spreads (max − min over
    /// the median), i.e. indistinguishable from the noise of repeats; `None` without samples.
    pub fn within_spread(&self) -> Option<bool> {
        let width = |s: Option<(f64, f64)>| s.map(|(lo, hi)| hi - lo);
        let w = match (width(self.base_spread), width(self.new_spread)) {
            (None, None) => return None,
            (a, b) => a.unwrap_or(0.0).max(b.unwrap_or(0.0)),
        };
        Some(self.relative_change()?.abs() <= w)
    }
}

/// A summary entry (observed rate) of either run, with its floor.
#[derive(Debug, Clone, PartialEq)]
pub struct RateComparison {
    pub key: String,
    pub base: Option<f64>,
    /// NaN if the new run has the key as `null`.
    pub new: Option<f64>,
    /// `summary.<key>_floor` of the new run, else of the baseline.
    pub floor: Option<f64>,
    pub status: RateStatus,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateStatus {
    /// At or above its floor.
    Ok,
    /// No floor: shown for information.
    NoFloor,
    /// Below its floor (or NaN): a regression.
    BelowFloor,
    /// The new run declares a floor but no rate: a regression.
    Missing,
    /// Only the baseline has this entry (and the new run no floor for it): listed.
    OnlyInBase,
}

/// One accuracy regression.
#[derive(Debug, Clone, PartialEq)]
pub struct Regression {
    pub suite: String,
    /// The row key, for error regressions.
    pub row: Option<String>,
    /// The error column or summary key.
    pub quantity: String,
    pub kind: RegressionKind,
    pub base: Option<f64>,
    pub new: Option<f64>,
    /// The largest allowed error, or the rate floor.
    pub limit: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RegressionKind {
    ErrorIncreased,
    ErrorNotFinite,
    RateBelowFloor,
    RateMissing,
}

impl fmt::Display for Regression {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let e = |x: Option<f64>| x.map_or(MISSING.to_string(), |x| format::sci(x, 3));
        let r = |x: Option<f64>| x.map_or(MISSING.to_string(), |x| format::sig(x, 3));
        let at = self
            .row
            .as_ref()
            .map_or(String::new(), |k| format!(" [{k}]"));
        write!(f, "{}{at} {}: ", self.suite, self.quantity)?;
        match self.kind {
            RegressionKind::ErrorIncreased => {
                let change = match (self.base, self.new) {
                    (Some(b), Some(n)) => rel_change(b, n)
                        .map_or(String::new(), |c| format!(" ({})", format::percent(c))),
                    _ => String::new(),
                };
                write!(
                    f,
                    "error {} → {}{change}, allowed up to {}",
                    e(self.base),
                    e(self.new),
                    e(self.limit)
                )
            }
            RegressionKind::ErrorNotFinite => {
                write!(f, "error {} → {} (not finite)", e(self.base), e(self.new))
            }
            RegressionKind::RateBelowFloor => write!(
                f,
                "rate {} below its floor {} (baseline {})",
                r(self.new),
                r(self.limit),
                r(self.base)
            ),
            RegressionKind::RateMissing => write!(
                f,
                "rate missing although a floor {} is declared",
                r(self.limit)
            ),
        }
    }
}

fn rel_change(base: f64, new: f64) -> Option<f64> {
    (base.is_finite() && new.is_finite() && base != 0.0).then(|| (new - base) / base)
}

/// A numeric cell: absent → `None`, `null` (NaN in JSON) → NaN.
fn value_of(row: &Row, column: &str) -> Option<f64> {
    match row.get(column)? {
        Value::Null => Some(f64::NAN),
        v => Some(v.as_f64().unwrap_or(f64::NAN)),
    }
}

/// Compares every suite of `new` with the suite of the same name in `base`.
pub fn compare(base: &[SuiteResult], new: &[SuiteResult], tol: &Tolerances) -> Comparison {
    let mut suites = Vec::new();
    let mut only_new = Vec::new();
    for n in new {
        match base.iter().find(|b| b.suite == n.suite) {
            Some(b) => suites.push(compare_suite(b, n, tol)),
            None => only_new.push(n.suite.clone()),
        }
    }
    let only_base = base
        .iter()
        .filter(|b| !new.iter().any(|n| n.suite == b.suite))
        .map(|b| b.suite.clone())
        .collect();
    Comparison {
        tolerances: tol.clone(),
        suites,
        suites_only_in_base: only_base,
        suites_only_in_new: only_new,
    }
}

fn union(a: Vec<String>, b: Vec<String>) -> Vec<String> {
    let mut out = a;
    for c in b {
        if !out.contains(&c) {
            out.push(c);
        }
    }
    out
}

fn keyed(r: &SuiteResult, notes: &mut Vec<String>, which: &str) -> Vec<(String, usize)> {
    let mut out: Vec<(String, usize)> = Vec::new();
    for (i, row) in r.rows.iter().enumerate() {
        let k = r.row_key(i, row);
        if out.iter().any(|(o, _)| *o == k) {
            notes.push(format!(
                "duplicate key `{k}` in the {which} run: only its first row is compared"
            ));
        } else {
            out.push((k, i));
        }
    }
    out
}

fn compare_suite(b: &SuiteResult, n: &SuiteResult, tol: &Tolerances) -> SuiteComparison {
    let mut notes = Vec::new();
    if b.key_columns() != n.key_columns() {
        notes.push(format!(
            "key columns differ: baseline {:?}, this run {:?}",
            b.key_columns(),
            n.key_columns()
        ));
    }
    let errors = union(n.error_columns(), b.error_columns());
    let times = union(n.time_columns(), b.time_columns());
    let bk = keyed(b, &mut notes, "baseline");
    let nk = keyed(n, &mut notes, "new");
    let mut rows = Vec::new();
    let mut only_new = Vec::new();
    for (key, ni) in &nk {
        let Some((_, bi)) = bk.iter().find(|(k, _)| k == key) else {
            only_new.push(key.clone());
            continue;
        };
        let (br, nr) = (&b.rows[*bi], &n.rows[*ni]);
        let mut errs = Vec::new();
        for c in &errors {
            let (bv, nv) = (value_of(br, c), value_of(nr, c));
            let status = match (bv, nv) {
                (None, None) => continue,
                (None, _) | (_, None) => ErrorStatus::Missing,
                (Some(bv), Some(nv)) => {
                    if !nv.is_finite() {
                        if bv.is_finite() {
                            ErrorStatus::NotFinite
                        } else {
                            ErrorStatus::Ok
                        }
                    } else if bv.is_finite()
                        && nv > tol.abs_error_floor
                        && nv > bv * (1.0 + tol.rel_error_increase)
                    {
                        ErrorStatus::Increased
                    } else {
                        ErrorStatus::Ok
                    }
                }
            };
            errs.push(ErrorChange {
                column: c.clone(),
                base: bv,
                new: nv,
                status,
            });
        }
        let ts = times
            .iter()
            .filter_map(|c| {
                let (bt, nt) = (median_time(br, c), median_time(nr, c));
                (bt.is_some() || nt.is_some()).then(|| TimeChange {
                    column: c.clone(),
                    base: bt,
                    new: nt,
                    base_spread: spread(br, c),
                    new_spread: spread(nr, c),
                })
            })
            .collect();
        rows.push(RowComparison {
            key: key.clone(),
            errors: errs,
            times: ts,
        });
    }
    let only_base = bk
        .iter()
        .filter(|(k, _)| !nk.iter().any(|(o, _)| o == k))
        .map(|(k, _)| k.clone())
        .collect();
    SuiteComparison {
        suite: n.suite.clone(),
        title: n.title(),
        rows,
        rows_only_in_base: only_base,
        rows_only_in_new: only_new,
        rates: compare_rates(b, n, tol),
        notes,
    }
}

/// Summary keys that hold a number (or `null` = NaN) and are not floors.
fn rate_keys(r: &SuiteResult) -> Vec<String> {
    r.summary
        .iter()
        .filter(|(k, v)| !k.ends_with("_floor") && (v.is_number() || v.is_null()))
        .map(|(k, _)| k.clone())
        .collect()
}

fn compare_rates(b: &SuiteResult, n: &SuiteResult, tol: &Tolerances) -> Vec<RateComparison> {
    let floor_of =
        |r: &SuiteResult, k: &str| r.summary.get(&format!("{k}_floor")).and_then(Value::as_f64);
    let keys: BTreeSet<String> = rate_keys(n).into_iter().chain(rate_keys(b)).collect();
    keys.into_iter()
        .map(|k| {
            let bv = b.summary.get(&k).map(|v| v.as_f64().unwrap_or(f64::NAN));
            let nv = n.summary.get(&k).map(|v| v.as_f64().unwrap_or(f64::NAN));
            let new_floor = floor_of(n, &k);
            let floor = new_floor.or_else(|| floor_of(b, &k));
            let status = match (nv, floor) {
                (Some(_), None) => RateStatus::NoFloor,
                (Some(_), Some(_)) if !tol.check_rate_floors => RateStatus::NoFloor,
                (Some(v), Some(fl)) => {
                    if v.is_finite() && v >= fl {
                        RateStatus::Ok
                    } else {
                        RateStatus::BelowFloor
                    }
                }
                (None, _) if new_floor.is_some() && tol.check_rate_floors => RateStatus::Missing,
                (None, _) => RateStatus::OnlyInBase,
            };
            RateComparison {
                key: k,
                base: bv,
                new: nv,
                floor,
                status,
            }
        })
        .collect()
}

impl Comparison {
    /// Every accuracy regression, suite by suite, rows before rates.
    pub fn regressions(&self) -> Vec<Regression> {
        let mut out = Vec::new();
        for s in &self.suites {
            for r in &s.rows {
                for e in &r.errors {
                    let kind = match e.status {
                        ErrorStatus::Increased => RegressionKind::ErrorIncreased,
                        ErrorStatus::NotFinite => RegressionKind::ErrorNotFinite,
                        _ => continue,
                    };
                    out.push(Regression {
                        suite: s.suite.clone(),
                        row: Some(r.key.clone()),
                        quantity: e.column.clone(),
                        kind,
                        base: e.base,
                        new: e.new,
                        limit: e
                            .base
                            .map(|b| b * (1.0 + self.tolerances.rel_error_increase)),
                    });
                }
            }
            for r in &s.rates {
                let kind = match r.status {
                    RateStatus::BelowFloor => RegressionKind::RateBelowFloor,
                    RateStatus::Missing => RegressionKind::RateMissing,
                    _ => continue,
                };
                out.push(Regression {
                    suite: s.suite.clone(),
                    row: None,
                    quantity: r.key.clone(),
                    kind,
                    base: r.base,
                    new: r.new,
                    limit: r.floor,
                });
            }
        }
        out
    }

    /// The widest spread of the timing repeats in either run, `(lo, hi)` relative to the
    /// median over every time of every row; `None` where no time has repeats.
    pub fn measured_spread(&self) -> Option<(f64, f64)> {
        self.suites
            .iter()
            .flat_map(|s| s.rows.iter().flat_map(|r| r.times.iter()))
            .flat_map(|t| [t.base_spread, t.new_spread])
            .flatten()
            .filter(|(lo, hi)| lo.is_finite() && hi.is_finite())
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }

    pub fn has_regression(&self) -> bool {
        !self.regressions().is_empty()
    }

    /// The comparison as Markdown: a verdict with the list of regressions, then per suite
    /// the errors (base → new, relative change), the summary rates against their floors, and
    /// the times (medians, both spreads, change). Suite headings are `###`, so that it can be
    /// embedded under a `##` section.
    pub fn to_markdown(&self) -> String {
        let mut md = String::new();
        let tol = &self.tolerances;
        let regressions = self.regressions();
        if regressions.is_empty() {
            md.push_str("**✔ No accuracy regression.**\n");
        } else {
            md.push_str(&format!(
                "**✘ {} accuracy regression{}:**\n\n",
                regressions.len(),
                if regressions.len() == 1 { "" } else { "s" }
            ));
            for r in &regressions {
                md.push_str(&format!("- {}\n", format::escape(&r.to_string())));
            }
        }
        md.push_str(&format!(
            "\nErrors may grow by up to {} (values ≤ {} are round-off and ignored){}. \
             Times are medians of the repeats with their spread (min…max relative to the \
             median); they are shown, never failed: {}, so a change inside the spreads is \
             noise.\n\n",
            format::percent(tol.rel_error_increase).trim_start_matches('+'),
            format::sci(tol.abs_error_floor, 1),
            if tol.check_rate_floors {
                "; observed rates must stay at or above their floors"
            } else {
                ""
            },
            match self.measured_spread() {
                Some((lo, hi)) => format!(
                    "the repeats measured here spread from {:.0} % to +{:.0} % around their \
                     medians (both runs, all times)",
                    lo * 100.0,
                    hi * 100.0
                ),
                None => "no time here has repeats, so no spread was measured".to_string(),
            }
        ));
        let list = |v: &[String]| {
            v.iter()
                .map(|s| format!("`{}`", format::escape(s)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        if !self.suites_only_in_base.is_empty() {
            md.push_str(&format!(
                "Suites only in the baseline: {}.\n\n",
                list(&self.suites_only_in_base)
            ));
        }
        if !self.suites_only_in_new.is_empty() {
            md.push_str(&format!(
                "Suites only in this run: {}.\n\n",
                list(&self.suites_only_in_new)
            ));
        }
        for s in &self.suites {
            md.push_str(&format!(
                "### {} (`{}`)\n\n",
                format::escape(&s.title),
                s.suite
            ));
            for note in &s.notes {
                md.push_str(&format!("- Note: {}\n", format::escape(note)));
            }
            if !s.rows_only_in_base.is_empty() {
                md.push_str(&format!(
                    "- Rows only in the baseline: {}\n",
                    list(&s.rows_only_in_base)
                ));
            }
            if !s.rows_only_in_new.is_empty() {
                md.push_str(&format!(
                    "- Rows only in this run: {}\n",
                    list(&s.rows_only_in_new)
                ));
            }
            if !(s.notes.is_empty()
                && s.rows_only_in_base.is_empty()
                && s.rows_only_in_new.is_empty())
            {
                md.push('\n');
            }
            md.push_str(&errors_table(s));
            md.push_str(&rates_table(s));
            md.push_str(&times_table(s));
        }
        md
    }
}

fn errors_table(s: &SuiteComparison) -> String {
    let mut cols: Vec<&str> = Vec::new();
    for r in &s.rows {
        for e in &r.errors {
            if !cols.contains(&e.column.as_str()) {
                cols.push(&e.column);
            }
        }
    }
    if cols.is_empty() {
        return String::new();
    }
    let mut md = format!("| row | {} |\n|---|", cols.join(" | "));
    md.push_str(&"---|".repeat(cols.len()));
    md.push('\n');
    let e = |x: Option<f64>| x.map_or(MISSING.to_string(), |x| format::sci(x, 3));
    for r in &s.rows {
        md.push_str(&format!("| {} |", format::escape(&r.key)));
        for c in &cols {
            let cell = match r.errors.iter().find(|x| x.column == *c) {
                None => MISSING.to_string(),
                Some(x) => {
                    let change = x
                        .relative_change()
                        .map_or(String::new(), |c| format!(" ({})", format::percent(c)));
                    let mark = match x.status {
                        ErrorStatus::Ok => "",
                        ErrorStatus::Increased | ErrorStatus::NotFinite => " ✘",
                        ErrorStatus::Missing => " (one run only)",
                    };
                    format!("{} → {}{change}{mark}", e(x.base), e(x.new))
                }
            };
            md.push_str(&format!(" {cell} |"));
        }
        md.push('\n');
    }
    md.push('\n');
    md
}

fn rates_table(s: &SuiteComparison) -> String {
    if s.rates.is_empty() {
        return String::new();
    }
    let r = |x: Option<f64>| x.map_or(MISSING.to_string(), |x| format::sig(x, 3));
    let mut md =
        String::from("| summary | baseline | this run | floor | |\n|---|---|---|---|---|\n");
    for x in &s.rates {
        let mark = match x.status {
            RateStatus::Ok => "✔",
            RateStatus::NoFloor => "",
            RateStatus::BelowFloor => "✘ below floor",
            RateStatus::Missing => "✘ missing",
            RateStatus::OnlyInBase => "baseline only",
        };
        md.push_str(&format!(
            "| `{}` | {} | {} | {} | {mark} |\n",
            x.key,
            r(x.base),
            r(x.new),
            r(x.floor)
        ));
    }
    md.push('\n');
    md
}

fn times_table(s: &SuiteComparison) -> String {
    if s.rows.iter().all(|r| r.times.is_empty()) {
        return String::new();
    }
    let t = |x: Option<f64>| x.map_or(MISSING.to_string(), format::time);
    let mut md = String::from(
        "| row | time | baseline | spread | this run | spread | change | |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for r in &s.rows {
        for x in &r.times {
            let noise = match x.within_spread() {
                Some(true) => "within spread",
                Some(false) => "beyond spread",
                None => "",
            };
            md.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {noise} |\n",
                format::escape(&r.key),
                x.column,
                t(x.base),
                format::spread(x.base_spread),
                t(x.new),
                format::spread(x.new_spread),
                x.relative_change()
                    .map_or(MISSING.to_string(), format::percent),
            ));
        }
    }
    md.push('\n');
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn run() -> Vec<SuiteResult> {
        let mut r = SuiteResult::new("mms-stokes");
        r.meta = json!({
            "title": "MMS Stokes", "key_columns": ["mesh", "level"],
            "error_columns": ["u_l2", "p_l2"], "time_columns": ["solve_s"],
            "h_column": "h", "group_column": "mesh"
        })
        .as_object()
        .unwrap()
        .clone();
        for l in 2..6 {
            let h = 0.5f64.powi(l);
            let row = json!({"mesh": "uniform", "level": l, "h": h, "u_l2": h.powi(3),
                             "p_l2": h * h, "solve_s": 0.01 * l as f64,
                             "solve_s_samples": [0.009 * l as f64, 0.01 * l as f64, 0.012 * l as f64]});
            r.rows.push(row.as_object().unwrap().clone());
        }
        r.summary = json!({"rate_u_l2": 3.0, "rate_u_l2_floor": 2.85, "rate_p_l2": 2.0})
            .as_object()
            .unwrap()
            .clone();
        let mut lu = SuiteResult::new("lu-crosscheck");
        lu.meta = json!({"key_columns": ["level"], "error_columns": ["diff"]})
            .as_object()
            .unwrap()
            .clone();
        lu.rows.push(
            json!({"level": 3, "diff": 1e-15})
                .as_object()
                .unwrap()
                .clone(),
        );
        vec![r, lu]
    }

    fn set(r: &mut SuiteResult, row: usize, col: &str, v: Value) {
        r.rows[row].insert(col.to_string(), v);
    }

    #[test]
    fn identical_runs_have_no_regression() {
        let c = compare(&run(), &run(), &Tolerances::default());
        assert!(!c.has_regression(), "{:?}", c.regressions());
        assert_eq!(c.suites.len(), 2);
        assert_eq!(c.suites[0].rows.len(), 4);
        let md = c.to_markdown();
        assert!(md.contains("No accuracy regression"));
        assert!(md.contains("| `rate_u_l2` | 3.00 | 3.00 | 2.85 | ✔ |"));
    }

    #[test]
    fn error_up_ten_percent_is_flagged() {
        let base = run();
        let mut new = run();
        let e = base[0].rows[3]["u_l2"].as_f64().unwrap();
        set(&mut new[0], 3, "u_l2", json!(e * 1.1));
        // +1 % stays within the default 2 %.
        let p = base[0].rows[2]["p_l2"].as_f64().unwrap();
        set(&mut new[0], 2, "p_l2", json!(p * 1.01));
        let c = compare(&base, &new, &Tolerances::default());
        let regs = c.regressions();
        assert_eq!(regs.len(), 1, "{regs:?}");
        assert_eq!(regs[0].kind, RegressionKind::ErrorIncreased);
        assert_eq!(regs[0].row.as_deref(), Some("mesh=uniform, level=5"));
        assert_eq!(regs[0].quantity, "u_l2");
        assert!(regs[0].to_string().contains("+10.0 %"));
        assert!(c.to_markdown().contains("✘ 1 accuracy regression:"));
    }

    #[test]
    fn round_off_and_nan() {
        let base = run();
        let mut new = run();
        set(&mut new[1], 0, "diff", json!(9e-15)); // 9× but round-off level
        set(&mut new[0], 0, "p_l2", Value::Null); // NaN in JSON
        let c = compare(&base, &new, &Tolerances::default());
        let regs = c.regressions();
        assert_eq!(regs.len(), 1, "{regs:?}");
        assert_eq!(regs[0].kind, RegressionKind::ErrorNotFinite);
    }

    #[test]
    fn rate_below_floor_is_flagged() {
        let base = run();
        let mut new = run();
        new[0].summary.insert("rate_u_l2".to_string(), json!(2.5));
        let c = compare(&base, &new, &Tolerances::default());
        let regs = c.regressions();
        assert_eq!(regs.len(), 1);
        assert_eq!(regs[0].kind, RegressionKind::RateBelowFloor);
        assert!(c.to_markdown().contains("✘ below floor"));
        // A declared floor without its rate also fails.
        new[0].summary.remove("rate_u_l2");
        let c = compare(&base, &new, &Tolerances::default());
        assert_eq!(c.regressions()[0].kind, RegressionKind::RateMissing);
    }

    #[test]
    fn doubled_time_is_shown_not_failed() {
        let base = run();
        let mut new = run();
        for i in 0..new[0].rows.len() {
            let t = new[0].rows[i]["solve_s"].as_f64().unwrap();
            set(&mut new[0], i, "solve_s", json!(2.0 * t));
            set(
                &mut new[0],
                i,
                "solve_s_samples",
                json!([1.8 * t, 2.0 * t, 2.4 * t]),
            );
        }
        let c = compare(&base, &new, &Tolerances::default());
        assert!(!c.has_regression());
        let t = &c.suites[0].rows[0].times[0];
        assert!((t.relative_change().unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(t.within_spread(), Some(false));
        let md = c.to_markdown();
        assert!(md.contains("+100 %"), "{md}");
        assert!(md.contains("-10…+20 %"), "{md}");
        // the sentence states the spread measured (baseline -10…+20 %), not a fixed figure
        assert_eq!(
            c.measured_spread()
                .map(|(a, b)| ((a * 100.0).round(), (b * 100.0).round())),
            Some((-10.0, 20.0))
        );
        assert!(
            md.contains("spread from -10 % to +20 %") && !md.contains("±25"),
            "{md}"
        );
    }

    #[test]
    fn rows_and_suites_in_one_run_only_are_listed() {
        let base = run();
        let mut new = run();
        new[0].rows.remove(0);
        new.remove(1);
        let c = compare(&base, &new, &Tolerances::default());
        assert!(!c.has_regression());
        assert_eq!(c.suites[0].rows_only_in_base, vec!["mesh=uniform, level=2"]);
        assert_eq!(c.suites_only_in_base, vec!["lu-crosscheck"]);
        let md = c.to_markdown();
        assert!(md.contains("Rows only in the baseline: `mesh=uniform, level=2`"));
    }

    #[test]
    fn load_file_and_errors() {
        let dir = std::env::temp_dir().join(format!("eulerfsi-compare-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let runs = run();
        // An array, and a sequence of objects.
        let arr = dir.join("array.json");
        std::fs::write(&arr, serde_json::to_string(&runs).unwrap()).unwrap();
        // Compare names and shapes: serde_json's default float parsing may differ by an ulp.
        let names = |v: &[SuiteResult]| {
            v.iter()
                .map(|r| (r.suite.clone(), r.rows.len()))
                .collect::<Vec<_>>()
        };
        assert_eq!(names(&load_results(&arr).unwrap()), names(&runs));
        let seq = dir.join("seq.jsonl");
        let text = runs
            .iter()
            .map(|r| serde_json::to_string(r).unwrap())
            .collect::<Vec<_>>()
            .join("\n");
        std::fs::write(&seq, text).unwrap();
        assert_eq!(names(&load_results(&seq).unwrap()), names(&runs));
        let bad = dir.join("bad.json");
        std::fs::write(&bad, "{\"suite\": 3").unwrap();
        let err = load_results(&bad).unwrap_err();
        assert!(matches!(err, CompareError::Json { .. }));
        assert!(err.to_string().contains("bad.json"), "{err}");
        let missing = dir.join("nope.json");
        let err = load_results(&missing).unwrap_err();
        assert!(matches!(err, CompareError::Io { .. }) && err.to_string().contains("nope.json"));
        let empty = dir.join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        assert!(matches!(
            load_results(&empty),
            Err(CompareError::NoResults { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
