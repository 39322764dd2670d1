//! The machine-readable result of one suite run, as written by `eulerfsi verify --json`
//! (issue #2): `{"suite": NAME, "rows": [...], "summary": {...}, "meta": {...}}`.
//!
//! Rows and summary are kept as JSON objects so that every suite can carry its own columns
//! while the report writer and `eulerfsi compare` treat them uniformly: a numeric column whose
//! name ends in `_s` is a time, anything else numeric is an accuracy figure.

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
