//! The machine-readable result of one suite run, as written by `eulerfsi verify --json`:
//! `{"suite": NAME, "rows": [...], "summary": {...}, "meta": {...}}`.
//!
//! Rows and summary are kept as JSON objects so that every suite can carry its own columns
//! while the report writer ([`crate::report`]) and `eulerfsi compare` ([`crate::compare`])
//! treat them uniformly. What a column *means* is declared in `meta`, not guessed from its
//! name, because "smaller is better" (an error) and "never fail on it" (a time) must not be
//! confused by a naming accident. The accessors live in [`crate::conventions`].
//!
//! # Conventions
//!
//! * `meta.key_columns` — array of column names that identify a row across runs, e.g.
//!   `["mesh","level"]` (MMS), `["level"]` (lu-crosscheck), `["scheme","dt"]` (theta-order).
//!   Two runs are compared row by row on these. Without it, rows are matched by position.
//! * `meta.error_columns` — accuracy columns, smaller is better, e.g. `["u_l2","u_h1","p_l2"]`.
//!   Only these are checked for regressions. Without it there are none.
//! * `meta.time_columns` — timing columns in seconds, e.g. `["assemble_s","solve_s"]`.
//!   Without it, every numeric column whose name ends in `_s` is a time.
//! * For every time column `X_s` a row may also carry `X_s_samples: [f64, ...]` (the repeats;
//!   `X_s` itself is their median). Times are compared as the change of the median, shown
//!   with the spread (min..max of the samples, as % of the median) of both runs, and are
//!   never a failure: on shared, noisy machines ±25 % between runs is ordinary.
//! * `meta.h_column` — the abscissa for rates and plots (`"h"`; `"dt"` for theta-order).
//!   Suites without it get a plain table and no plots.
//! * `meta.group_column` (optional) — rows are split into series by its value (`"mesh"` =
//!   uniform / distorted, `"scheme"` = be / cn / fs); one convergence table per group.
//! * `meta.variant_columns` (optional) — `{column: default value}`, e.g.
//!   `{"pressure_basis": "non-parametric"}`: a row whose value differs from the default is a
//!   variant of the method; it gets its own row key (`…, pressure_basis=mapped`) and its own
//!   series (group `<group>_<value>`, e.g. `trapezoid_mapped`). Rows at the default, or
//!   without the column (runs older than it), are keyed and grouped as if it did not exist,
//!   so adding a variant column does not break the comparison with a committed baseline.
//! * `summary.rate_<err>` (or `rate_<err>_<group>`; theta-order uses `order_be`, ...) — the
//!   observed rate between the two finest levels; `summary.<rate key>_floor` (e.g.
//!   `rate_u_l2_floor: 2.85`) is its lower bound: a rate below its floor is an accuracy
//!   failure. [`crate::convergence::finest_rates`] computes rates by this convention.
//! * `meta.title`, `meta.description` (a Markdown paragraph: setup, exact solution, what is
//!   expected), `meta.expected_slopes` (`{error column: theoretical slope}`, drawn as dashed
//!   reference lines; a key `<err>_<group>`, e.g. `u_l2_be: 1`, overrides it for one group),
//!   and when known `meta.commit`, `meta.machine`, `meta.date`.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// One row as stored: column → value. Suites fill rows from typed structs ([`to_row`]), so
/// a column's name and type are declared once, in the struct.
pub type Row = Map<String, Value>;

/// A typed row (`#[derive(Serialize)]` struct) as a stored row; its fields are the columns.
pub fn to_row<T: Serialize>(row: &T) -> Row {
    match serde_json::to_value(row).expect("a row struct is serialisable") {
        Value::Object(m) => m,
        other => panic!("a row must serialise to an object, got {other}"),
    }
}

/// The conventions of `meta` a suite declares (see the module doc), typed; the suite adds
/// its own entries (series, interfaces, intervals, …) beside them.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Meta {
    pub key_columns: Vec<&'static str>,
    pub error_columns: Vec<String>,
    pub time_columns: Vec<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_column: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub group_column: Option<&'static str>,
    /// `{column: default value}`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variant_columns: Option<Map<String, Value>>,
    /// `{error column (or <err>_<group>): slope}`; `Some(empty)` is written as `{}`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub expected_slopes: Option<Map<String, Value>>,
    pub title: String,
    pub description: String,
}

/// A lower (floor) or upper (ceiling) bound on a summary entry: stored as
/// `summary.<key>_floor` / `summary.<key>_ceiling`, judged by [`failed_floors`].
#[derive(Debug, Clone, PartialEq)]
pub struct Bound {
    pub key: String,
    pub kind: BoundKind,
    pub value: Value,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundKind {
    Floor,
    Ceiling,
}

impl Bound {
    pub fn floor(key: impl Into<String>, value: impl Into<Value>) -> Self {
        Self {
            key: key.into(),
            kind: BoundKind::Floor,
            value: value.into(),
        }
    }
    pub fn ceiling(key: impl Into<String>, value: impl Into<Value>) -> Self {
        Self {
            key: key.into(),
            kind: BoundKind::Ceiling,
            value: value.into(),
        }
    }
    /// The summary key that stores it.
    pub fn summary_key(&self) -> String {
        match self.kind {
            BoundKind::Floor => format!("{}_floor", self.key),
            BoundKind::Ceiling => format!("{}_ceiling", self.key),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SuiteResult {
    pub suite: String,
    pub rows: Vec<Row>,
    #[serde(default)]
    pub summary: Map<String, Value>,
    /// Where and how it ran: commit, machine, date, repeats, notes.
    #[serde(default)]
    pub meta: Map<String, Value>,
}

impl SuiteResult {
    pub fn new(suite: &str) -> Self {
        Self {
            suite: suite.to_string(),
            rows: Vec::new(),
            summary: Map::new(),
            meta: Map::new(),
        }
    }

    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("a suite result is always serialisable")
    }

    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }

    /// Appends a typed row.
    pub fn push_row<T: Serialize>(&mut self, row: &T) {
        self.rows.push(to_row(row));
    }

    /// Writes the declared conventions into `meta` (other meta entries are kept).
    pub fn set_meta(&mut self, meta: Meta) {
        if let Value::Object(m) = serde_json::to_value(meta).expect("meta is serialisable") {
            self.meta.extend(m);
        }
    }

    /// Writes the bounds into the summary.
    pub fn set_bounds(&mut self, bounds: Vec<Bound>) {
        for b in bounds {
            self.summary.insert(b.summary_key(), b.value);
        }
    }
}

/// A JSON array of numbers as f64 (NaN for an entry that is not a number, e.g. `null`);
/// empty for anything but an array.
pub fn f64_array(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
        .unwrap_or_default()
}

/// A numeric field of a row, if present.
pub fn num(row: &Row, key: &str) -> Option<f64> {
    row.get(key).and_then(Value::as_f64)
}

/// Summary entries that violate their floor (`<key>_floor`) or ceiling (`<key>_ceiling`).
/// A bounded entry that is missing or not a number fails too: serde_json turns a NaN into
/// `null`, so a NaN rate or error arrives here as a non-number and must not pass unseen.
pub fn failed_floors(r: &SuiteResult) -> Vec<String> {
    let mut out = Vec::new();
    for (bound_key, bound) in &r.summary {
        let Some(b) = bound.as_f64() else { continue };
        let (k, is_floor) = if let Some(k) = bound_key.strip_suffix("_floor") {
            (k, true)
        } else if let Some(k) = bound_key.strip_suffix("_ceiling") {
            (k, false)
        } else {
            continue;
        };
        let x = r.summary.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
        let which = if is_floor { "floor" } else { "ceiling" };
        if x.is_nan() {
            out.push(format!(
                "{}: {k} is missing or not a number (its {which} is {b:e})",
                r.suite
            ));
        } else if is_floor && x < b {
            out.push(format!("{}: {k} = {x:.3} below its floor {b}", r.suite));
        } else if !is_floor && x > b {
            out.push(format!(
                "{}: {k} = {x:.3e} above its ceiling {b:e}",
                r.suite
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn bounds_fail_on_violation_and_on_a_missing_or_nan_value() {
        let mut r = SuiteResult::new("t");
        r.summary = json!({
            "rate": 2.0, "rate_floor": 1.9,
            "low": 1.0, "low_floor": 1.9,
            "err": 1e-3, "err_ceiling": 1e-4,
            "nan_err": f64::NAN, "nan_err_ceiling": 1e-4,
            "gone_floor": 1.0,
            "err_target": 1e-4
        })
        .as_object()
        .unwrap()
        .clone();
        let f = failed_floors(&r);
        assert_eq!(f.len(), 4, "{f:?}");
        for k in ["low", "err", "nan_err", "gone"] {
            assert!(
                f.iter().any(|m| m.starts_with(&format!("t: {k} "))),
                "{k}: {f:?}"
            );
        }
    }
}
