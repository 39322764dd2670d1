//! The machine-readable result of one suite run, as written by `eulerfsi verify --json`
//! (issue #2): `{"suite": NAME, "rows": [...], "summary": {...}, "meta": {...}}`.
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

pub type Row = Map<String, Value>;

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
}

/// A numeric field of a row, if present.
pub fn num(row: &Row, key: &str) -> Option<f64> {
    row.get(key).and_then(Value::as_f64)
}
