//! The cylinder-shear area table at levels 3–4, as an insta snapshot rounded to 4
//! significant digits, plus the figures asked of it: the area error ten times below the
//! thesis' at every time, the shape recovered to within 0.1 h at t = 12, stretched at t = 2.
//! A change of the model's numbers shows up as a snapshot diff: update deliberately
//! (`cargo insta review`) and say why in the commit.

use eulerfsi_harness::suites::area_table::{self, AreaTableConfig};
use eulerfsi_harness::suites::Levels;

/// 4 significant digits.
fn sig4(v: &serde_json::Value) -> String {
    match v.as_f64() {
        Some(x) => format!("{x:.3e}"),
        None => v.to_string(),
    }
}

#[test]
fn area_table_levels_3_4() {
    let cfg = AreaTableConfig {
        levels: Levels { first: 3, last: 4 },
        ..AreaTableConfig::default()
    };
    let result = area_table::run(&cfg).expect("the scene runs");
    let cols = [
        "formulation",
        "level",
        "ndof",
        "nel",
        "area_t0",
        "area_t2",
        "area_t12",
        "err_t0_pct",
        "err_t2_pct",
        "err_t12_pct",
        "taylor_d_t2",
        "radius_dev_t12",
        "b_min_eig",
    ];
    let mut table = format!("| {} |\n", cols.join(" | "));
    table.push_str(&format!("|{}\n", "---|".repeat(cols.len())));
    for row in &result.rows {
        let cells: Vec<String> = cols
            .iter()
            .map(|c| match &row[*c] {
                serde_json::Value::String(s) => s.clone(),
                v if v.is_u64() => v.to_string(),
                v => sig4(v),
            })
            .collect();
        table.push_str(&format!("| {} |\n", cells.join(" | ")));
        // the figures, asserted where they are cheap: ten times below the thesis' error at
        // every time, recovered (radius within 0.1 h of 0.5 at t = 12), stretched at t = 2
        let level = row["level"].as_u64().unwrap();
        let h = row["h"].as_f64().unwrap();
        for t in ["t0", "t2", "t12"] {
            let ours = row[&format!("err_{t}_pct")].as_f64().unwrap();
            let thesis = row[&format!("thesis_err_{t}_pct")].as_f64().unwrap();
            assert!(
                10.0 * ours < thesis,
                "level {level} {t}: {ours} % not ten times below the thesis' {thesis} %"
            );
        }
        assert!(row["radius_dev_t12"].as_f64().unwrap() < 0.1 * h, "{row:?}");
        assert!(row["taylor_d_t2"].as_f64().unwrap() > 0.1, "{row:?}");
    }
    insta::assert_snapshot!("area_table_levels_3_4", table);
}
