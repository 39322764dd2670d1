//! Accessors for the `meta` conventions documented in [`crate::results`].
//!
//! Everything that reads a [`SuiteResult`] (report, plots, compare) goes through these, so
//! that the fallbacks for a missing convention are the same everywhere.

use crate::results::{num, Row, SuiteResult};
use serde_json::Value;

/// Suffix of the per-repeat samples of a time column: `X_s` → `X_s_samples`.
pub const SAMPLES_SUFFIX: &str = "_samples";

impl SuiteResult {
    fn meta_str_list(&self, key: &str) -> Option<Vec<String>> {
        let list = self.meta.get(key)?.as_array()?;
        Some(
            list.iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect(),
        )
    }

    fn meta_str(&self, key: &str) -> Option<String> {
        match self.meta.get(key)? {
            Value::String(s) if !s.is_empty() => Some(s.clone()),
            _ => None,
        }
    }

    /// Every column that occurs in some row, in order of first appearance.
    pub fn columns(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for row in &self.rows {
            for k in row.keys() {
                if !out.iter().any(|c| c == k) {
                    out.push(k.clone());
                }
            }
        }
        out
    }

    /// `meta.key_columns`; empty means "match rows by position".
    pub fn key_columns(&self) -> Vec<String> {
        self.meta_str_list("key_columns").unwrap_or_default()
    }

    /// `meta.error_columns`; empty if not declared (nothing is then checked for accuracy).
    pub fn error_columns(&self) -> Vec<String> {
        self.meta_str_list("error_columns").unwrap_or_default()
    }

    /// `meta.time_columns`, or else every numeric column named `*_s`.
    pub fn time_columns(&self) -> Vec<String> {
        if let Some(list) = self.meta_str_list("time_columns") {
            return list;
        }
        self.columns()
            .into_iter()
            .filter(|c| c.ends_with("_s") && self.rows.iter().any(|r| num(r, c).is_some()))
            .collect()
    }

    /// `meta.h_column`: the abscissa of rates and plots.
    pub fn h_column(&self) -> Option<String> {
        self.meta_str("h_column")
    }

    /// `meta.group_column`: rows are split into series by its value.
    pub fn group_column(&self) -> Option<String> {
        self.meta_str("group_column")
    }

    /// `meta.variant_columns` as (column, default value), in the meta's order: columns that
    /// name a variant of the method (`pressure_basis`, default `non-parametric`).
    pub fn variant_columns(&self) -> Vec<(String, String)> {
        let Some(map) = self.meta.get("variant_columns").and_then(Value::as_object) else {
            return Vec::new();
        };
        map.iter().map(|(k, v)| (k.clone(), key_text(v))).collect()
    }

    /// The variant columns of `row` whose value is not their default, with that value
    /// (`[("pressure_basis", "mapped")]`); empty for a row of the default method or one
    /// without the columns (a run older than the columns).
    pub fn row_variants(&self, row: &Row) -> Vec<(String, String)> {
        self.variant_columns()
            .into_iter()
            .filter_map(|(c, default)| {
                let v = key_text(row.get(&c)?);
                (v != default).then_some((c, v))
            })
            .collect()
    }

    /// `meta.expected_slopes` as (error column, slope), in the order of the error columns
    /// (then any others alphabetically).
    pub fn expected_slopes(&self) -> Vec<(String, f64)> {
        let Some(map) = self.meta.get("expected_slopes").and_then(Value::as_object) else {
            return Vec::new();
        };
        let errors = self.error_columns();
        let mut out: Vec<(String, f64)> = errors
            .iter()
            .filter_map(|c| map.get(c).and_then(Value::as_f64).map(|s| (c.clone(), s)))
            .collect();
        for (k, v) in map {
            if !errors.contains(k) {
                if let Some(s) = v.as_f64() {
                    out.push((k.clone(), s));
                }
            }
        }
        out
    }

    /// The theoretical slope of one error column, if declared.
    pub fn expected_slope(&self, column: &str) -> Option<f64> {
        self.meta
            .get("expected_slopes")?
            .as_object()?
            .get(column)?
            .as_f64()
    }

    /// `meta.title`, or the suite name.
    pub fn title(&self) -> String {
        self.meta_str("title").unwrap_or_else(|| self.suite.clone())
    }

    /// `meta.description` (Markdown).
    pub fn description(&self) -> Option<String> {
        self.meta_str("description")
    }

    /// A string meta field (`commit`, `machine`, `date`, ...), if present and non-empty.
    pub fn meta_text(&self, key: &str) -> Option<String> {
        match self.meta.get(key)? {
            Value::String(s) if !s.is_empty() => Some(s.clone()),
            Value::Null => None,
            v @ (Value::Number(_) | Value::Bool(_)) => Some(v.to_string()),
            _ => None,
        }
    }

    /// The identity of row `index` across runs: `mesh=uniform, level=3`, or `#3` when the
    /// suite declares no key columns; a row of a non-default variant has it appended
    /// (`mesh=trapezoid, level=3, pressure_basis=mapped`), so rows of the default keep the
    /// keys they had before the variant column existed.
    pub fn row_key(&self, index: usize, row: &Row) -> String {
        let keys = self.key_columns();
        if keys.is_empty() {
            return format!("#{index}");
        }
        keys.iter()
            .map(|k| format!("{k}={}", row.get(k).map_or("?".to_string(), key_text)))
            .chain(
                self.row_variants(row)
                    .into_iter()
                    .map(|(c, v)| format!("{c}={v}")),
            )
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl SuiteResult {
    /// Adds the rows of `other` (another run of the same suite): a row of `other` replaces
    /// the one with the same key ([`SuiteResult::row_key`]), new keys are appended in
    /// `other`'s order; `other`'s summary entries are added.
    pub fn merge_rows_by_key(&mut self, other: &SuiteResult) {
        for (i, row) in other.rows.iter().enumerate() {
            let key = other.row_key(i, row);
            let keep: Vec<bool> = self
                .rows
                .iter()
                .enumerate()
                .map(|(j, r)| self.row_key(j, r) != key)
                .collect();
            let mut keep = keep.into_iter();
            self.rows.retain(|_| keep.next().unwrap_or(true));
            self.rows.push(row.clone());
        }
        self.summary
            .extend(other.summary.iter().map(|(k, v)| (k.clone(), v.clone())));
    }
}

/// A JSON value as it appears in a row key: strings bare, integral numbers without `.0`.
pub fn key_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.to_string()
            } else if let Some(f) = n.as_f64() {
                if f.fract() == 0.0 && f.abs() < 1e15 {
                    format!("{}", f as i64)
                } else {
                    format!("{f}")
                }
            } else {
                n.to_string()
            }
        }
        Value::Null => "null".to_string(),
        other => other.to_string(),
    }
}

/// The repeats of time column `column` in `row` (`<column>_samples`), finite values only.
pub fn samples(row: &Row, column: &str) -> Option<Vec<f64>> {
    let list = row.get(&format!("{column}{SAMPLES_SUFFIX}"))?.as_array()?;
    let v: Vec<f64> = list
        .iter()
        .filter_map(Value::as_f64)
        .filter(|x| x.is_finite())
        .collect();
    (!v.is_empty()).then_some(v)
}

/// The median of a time column: the column itself, or the median of its samples.
pub fn median_time(row: &Row, column: &str) -> Option<f64> {
    num(row, column)
        .filter(|x| x.is_finite())
        .or_else(|| samples(row, column).map(|s| median(&s)))
}

/// The spread of the repeats of a time column relative to its median:
/// `(min/median − 1, max/median − 1)`, e.g. `(-0.04, 0.09)` for −4 % … +9 %.
pub fn spread(row: &Row, column: &str) -> Option<(f64, f64)> {
    let s = samples(row, column)?;
    let med = median_time(row, column)?;
    if med <= 0.0 {
        return None;
    }
    let lo = s.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((lo / med - 1.0, hi / med - 1.0))
}

/// Median of a non-empty slice (mean of the two middle values for even length).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn result(meta: Value, rows: Vec<Value>) -> SuiteResult {
        let mut r = SuiteResult::new("t");
        r.meta = meta.as_object().unwrap().clone();
        r.rows = rows
            .into_iter()
            .map(|v| v.as_object().unwrap().clone())
            .collect();
        r
    }

    #[test]
    fn fallbacks_and_keys() {
        let r = result(
            json!({"key_columns": ["mesh", "level"]}),
            vec![json!({"mesh": "uniform", "level": 3, "solve_s": 0.1, "n_s": "x"})],
        );
        assert_eq!(r.time_columns(), vec!["solve_s".to_string()]);
        assert!(r.error_columns().is_empty());
        assert_eq!(r.row_key(0, &r.rows[0]), "mesh=uniform, level=3");
        let r = result(json!({}), vec![json!({"a": 1.0})]);
        assert_eq!(r.row_key(4, &r.rows[0]), "#4");
        // a variant column: the default (or its absence) leaves the key as it was
        let r = result(
            json!({"key_columns": ["mesh", "level"], "variant_columns": {"basis": "np"}}),
            vec![
                json!({"mesh": "t", "level": 3, "basis": "np"}),
                json!({"mesh": "t", "level": 3, "basis": "mapped"}),
                json!({"mesh": "t", "level": 3}),
            ],
        );
        assert_eq!(r.row_key(0, &r.rows[0]), "mesh=t, level=3");
        assert_eq!(r.row_key(1, &r.rows[1]), "mesh=t, level=3, basis=mapped");
        assert_eq!(r.row_key(2, &r.rows[2]), "mesh=t, level=3");
        assert_eq!(key_text(&json!(3.0)), "3");
        assert_eq!(key_text(&json!(0.125)), "0.125");
    }

    #[test]
    fn median_and_spread() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        let row = json!({"solve_s": 2.0, "solve_s_samples": [1.5, 2.0, 3.0]});
        let row = row.as_object().unwrap();
        let (lo, hi) = spread(row, "solve_s").unwrap();
        assert!((lo + 0.25).abs() < 1e-12 && (hi - 0.5).abs() < 1e-12);
        let row = json!({"solve_s_samples": [1.0, 5.0, 3.0]});
        assert_eq!(median_time(row.as_object().unwrap(), "solve_s"), Some(3.0));
    }
}
