//! Series and observed rates of convergence.
//!
//! The observed rate between two consecutive levels is
//! `log(e_{k−1}/e_k) / log(h_{k−1}/h_k)`: the slope of the error in a log–log plot. It is the
//! quantity a discretisation's theory predicts (h³ for ‖u−u_h‖_L2 in Q2/P1, Δt² for
//! Crank–Nicolson), and unlike the errors themselves it does not depend on the constant in
//! front, so it can be checked against a floor that holds on every machine.

use std::collections::BTreeMap;

use crate::results::{num, Row, SuiteResult};

/// The rows of one value of `meta.group_column` and one variant (`meta.variant_columns`),
/// or all rows, ordered coarse → fine by the h column (descending h); rows without a
/// numeric h come last, in their original order.
#[derive(Debug, Clone)]
pub struct Group<'a> {
    /// The value of the group column (`"distorted"`), followed by `_<value>` of each
    /// non-default variant (`"trapezoid_mapped"`); `None` if the suite is not grouped and
    /// the rows are of the default variant.
    pub name: Option<String>,
    /// The non-default variant columns of the group's rows with their values.
    pub variants: Vec<(String, String)>,
    pub rows: Vec<&'a Row>,
}

/// Splits the rows into groups in order of first appearance, each sorted coarse → fine.
pub fn groups(result: &SuiteResult) -> Vec<Group<'_>> {
    let group_col = result.group_column();
    let mut out: Vec<Group<'_>> = Vec::new();
    for row in &result.rows {
        let variants = result.row_variants(row);
        let base = group_col.as_ref().map(|g| {
            row.get(g)
                .map_or("?".to_string(), crate::conventions::key_text)
        });
        let name = if variants.is_empty() {
            base
        } else {
            let v: Vec<&str> = variants.iter().map(|(_, v)| v.as_str()).collect();
            Some(match base {
                Some(b) => format!("{b}_{}", v.join("_")),
                None => v.join("_"),
            })
        };
        match out.iter_mut().find(|g| g.name == name) {
            Some(g) => g.rows.push(row),
            None => out.push(Group {
                name,
                variants,
                rows: vec![row],
            }),
        }
    }
    if let Some(h) = result.h_column() {
        for g in &mut out {
            // Stable: equal h (or none) keep the suite's order.
            g.rows.sort_by(|a, b| match (num(a, &h), num(b, &h)) {
                (Some(x), Some(y)) => y.total_cmp(&x),
                (Some(_), None) => std::cmp::Ordering::Less,
                (None, Some(_)) => std::cmp::Ordering::Greater,
                (None, None) => std::cmp::Ordering::Equal,
            });
        }
    }
    out
}

/// The observed rate between a coarse (`e0`, `h0`) and a fine (`e1`, `h1`) level; `None` if
/// a value is non-positive or non-finite or the two h are equal.
pub fn rate(e0: f64, e1: f64, h0: f64, h1: f64) -> Option<f64> {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(e0) && ok(e1) && ok(h0) && ok(h1)) || h0 == h1 {
        return None;
    }
    let r = (e0 / e1).ln() / (h0 / h1).ln();
    r.is_finite().then_some(r)
}

/// The Δt → 0 value of a quantity computed with a second-order scheme at Δt and Δt/r:
/// v(0) = v(Δt/r) + (v(Δt/r) − v(Δt))/(r² − 1) (Richardson; r = 2 gives the familiar /3).
pub fn richardson_dt0(at_dt: f64, at_small_dt: f64, r: f64) -> f64 {
    at_small_dt + (at_small_dt - at_dt) / (r * r - 1.0)
}

/// The observed order in Δt of a quantity from its values at three steps `dt` (any order,
/// in a constant ratio): log|(v₀ − v₁)/(v₁ − v₂)| / log(Δt₀/Δt₁) for Δt₀ > Δt₁ > Δt₂. Exact
/// for v(Δt) = v₀ + c Δt^p; `None` when the differences vanish or are not finite.
pub fn observed_order_dt(values: [(f64, f64); 3]) -> Option<f64> {
    let mut v = values;
    v.sort_by(|a, b| b.0.total_cmp(&a.0));
    let ratio = (v[0].1 - v[1].1) / (v[1].1 - v[2].1);
    let order = ratio.abs().ln() / (v[0].0 / v[1].0).ln();
    order.is_finite().then_some(order)
}

/// The rate of `err` between each row and the previous one (`None` for the first row and
/// wherever a value is missing). `rows` must be ordered coarse → fine, as [`groups`] gives.
pub fn consecutive_rates(rows: &[&Row], h: &str, err: &str) -> Vec<Option<f64>> {
    let mut out = vec![None; rows.len()];
    for k in 1..rows.len() {
        out[k] = match (
            num(rows[k - 1], err),
            num(rows[k], err),
            num(rows[k - 1], h),
            num(rows[k], h),
        ) {
            (Some(e0), Some(e1), Some(h0), Some(h1)) => rate(e0, e1, h0, h1),
            _ => None,
        };
    }
    out
}

/// The observed rate of every error column between the two finest levels of each group,
/// keyed by the summary convention: `rate_<err>` for an ungrouped suite,
/// `rate_<err>_<group>` for a grouped one. Suites that want other names (theta-order's
/// `order_be`) fill their summary themselves.
pub fn finest_rates(result: &SuiteResult) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    let Some(h) = result.h_column() else {
        return out;
    };
    for g in groups(result) {
        for err in result.error_columns() {
            // The two finest rows that have both values.
            let valid: Vec<&Row> = g
                .rows
                .iter()
                .copied()
                .filter(|r| num(r, &h).is_some() && num(r, &err).is_some())
                .collect();
            if valid.len() < 2 {
                continue;
            }
            let (c, f) = (valid[valid.len() - 2], valid[valid.len() - 1]);
            if let Some(r) = rate(
                num(c, &err).unwrap_or(f64::NAN),
                num(f, &err).unwrap_or(f64::NAN),
                num(c, &h).unwrap_or(f64::NAN),
                num(f, &h).unwrap_or(f64::NAN),
            ) {
                let key = match &g.name {
                    Some(name) => format!("rate_{err}_{name}"),
                    None => format!("rate_{err}"),
                };
                out.insert(key, r);
            }
        }
    }
    out
}

/// The error column a summary key refers to: `rate_u_l2_distorted` → `u_l2` (the longest
/// declared error column that matches), for showing the expected slope beside it.
pub fn error_column_of_rate_key<'a>(key: &str, error_columns: &'a [String]) -> Option<&'a str> {
    let rest = key.strip_prefix("rate_")?;
    error_columns
        .iter()
        .filter(|c| rest == c.as_str() || rest.starts_with(&format!("{c}_")))
        .max_by_key(|c| c.len())
        .map(String::as_str)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn richardson_removes_the_second_order_term() {
        // v(Δt) = 0.987 − 40 Δt²: exact at Δt → 0 from Δt = 0.01 and 0.005, or 0.004
        let v = |dt: f64| 0.987 - 40.0 * dt * dt;
        assert!((richardson_dt0(v(0.01), v(0.005), 2.0) - 0.987).abs() < 1e-14);
        assert!((richardson_dt0(v(0.01), v(0.004), 2.5) - 0.987).abs() < 1e-14);
    }

    #[test]
    fn observed_order_of_a_power_law() {
        let v = |dt: f64| 0.18 + 3.0 * dt.powf(1.7);
        let o = observed_order_dt([(0.05, v(0.05)), (0.1, v(0.1)), (0.025, v(0.025))]);
        assert!((o.unwrap() - 1.7).abs() < 1e-12);
        assert_eq!(
            observed_order_dt([(0.1, 1.0), (0.05, 1.0), (0.025, 1.0)]),
            None
        );
    }
    use serde_json::json;

    /// e = C·h^p on levels 2..6, two groups with different p, rows deliberately shuffled.
    fn synthetic() -> SuiteResult {
        let mut r = SuiteResult::new("synthetic");
        r.meta = json!({
            "key_columns": ["mesh", "level"], "error_columns": ["e"],
            "h_column": "h", "group_column": "mesh"
        })
        .as_object()
        .unwrap()
        .clone();
        for level in [4, 2, 6, 3, 5] {
            let h = 0.5f64.powi(level);
            for (mesh, p) in [("uniform", 3.0), ("distorted", 2.0)] {
                let row = json!({"mesh": mesh, "level": level, "h": h, "e": 7.0 * h.powf(p)});
                r.rows.push(row.as_object().unwrap().clone());
            }
        }
        r
    }

    #[test]
    fn rate_of_h_cubed_is_three() {
        let r = rate(0.5f64.powi(3), 0.25f64.powi(3), 0.5, 0.25).unwrap();
        assert!((r - 3.0).abs() < 1e-12);
        assert_eq!(crate::format::sig(r, 3), "3.00");
        assert_eq!(rate(0.0, 1.0, 0.5, 0.25), None);
        assert_eq!(rate(1.0, 1.0, 0.5, 0.5), None);
        assert_eq!(rate(f64::NAN, 1.0, 0.5, 0.25), None);
    }

    #[test]
    fn groups_sorted_and_rates_per_pair() {
        let r = synthetic();
        let gs = groups(&r);
        assert_eq!(gs.len(), 2);
        assert_eq!(gs[0].name.as_deref(), Some("uniform"));
        let levels: Vec<f64> = gs[0]
            .rows
            .iter()
            .map(|r| num(r, "level").unwrap())
            .collect();
        assert_eq!(levels, vec![2.0, 3.0, 4.0, 5.0, 6.0]);
        let rates = consecutive_rates(&gs[0].rows, "h", "e");
        assert_eq!(rates[0], None);
        for x in &rates[1..] {
            assert!((x.unwrap() - 3.0).abs() < 1e-10);
        }
        let fin = finest_rates(&r);
        assert!((fin["rate_e_uniform"] - 3.0).abs() < 1e-10);
        assert!((fin["rate_e_distorted"] - 2.0).abs() < 1e-10);
    }

    #[test]
    fn a_variant_column_makes_its_own_series() {
        let mut r = synthetic();
        r.meta
            .insert("variant_columns".into(), json!({"basis": "np"}));
        for level in [2, 3, 4] {
            let h = 0.5f64.powi(level);
            let row = json!({"mesh": "distorted", "basis": "mapped", "level": level, "h": h,
                             "e": h});
            r.rows.push(row.as_object().unwrap().clone());
        }
        let gs = groups(&r);
        let names: Vec<&str> = gs.iter().filter_map(|g| g.name.as_deref()).collect();
        assert_eq!(names, ["uniform", "distorted", "distorted_mapped"]);
        assert_eq!(
            gs[2].variants,
            [("basis".to_string(), "mapped".to_string())]
        );
        assert!(gs[1].variants.is_empty());
        let fin = finest_rates(&r);
        assert!((fin["rate_e_distorted"] - 2.0).abs() < 1e-10);
        assert!((fin["rate_e_distorted_mapped"] - 1.0).abs() < 1e-10);
    }

    #[test]
    fn rate_key_to_column() {
        let cols = vec!["u".to_string(), "u_l2".to_string(), "p_l2".to_string()];
        assert_eq!(
            error_column_of_rate_key("rate_u_l2_distorted", &cols),
            Some("u_l2")
        );
        assert_eq!(error_column_of_rate_key("rate_p_l2", &cols), Some("p_l2"));
        assert_eq!(error_column_of_rate_key("order_be", &cols), None);
    }
}
