//! `speed-vs-ngsolve`: our Stokes times beside NGSolve's, a companion of `mms-stokes`. Ours
//! are the `mms-stokes` uniform rows of the same run; NGSolve's are measured in the same
//! run by the peer script `references/peers/ngsolve_stokes.py` where `import ngsolve`
//! works, else they are the stored figures of `references/ngsolve-stokes-q2p1.json`, and
//! the table says so ("stored, <date>, <machine>"): stored figures from another day judge
//! nothing, and nothing here is a target.

use serde::Serialize;
use serde_json::Value;

use crate::common::{reference, references_dir, HarnessError};
use crate::results::{num, Meta, SuiteResult};

/// One level: NGSolve's and our assembly and solve times.
#[derive(Debug, Clone, Serialize)]
pub struct SpeedRow {
    pub level: usize,
    /// As in the `mms-stokes` row.
    pub ndof: Value,
    pub ngsolve_assemble_s: f64,
    pub assemble_s: f64,
    pub setup_s: f64,
    pub ngsolve_solve_s: f64,
    pub solve_s: f64,
    pub ngsolve_total_s: f64,
    pub total_s: f64,
    /// NGSolve total / ours (> 1: we are faster).
    pub speedup: f64,
}

/// Where the NGSolve figures of the table come from.
#[derive(Debug, Clone, PartialEq)]
pub enum PeerSource {
    /// Run by the peer script in this report.
    Measured,
    /// The stored reference: "<date>, <machine>".
    Stored(String),
}

impl PeerSource {
    /// The label of the NGSolve columns: `measured in this run` or `stored, <date>, <machine>`.
    pub fn label(&self) -> String {
        match self {
            PeerSource::Measured => "measured in this run".to_string(),
            PeerSource::Stored(when) => format!("stored, {when}"),
        }
    }
}

/// "<date>, <machine>" of the stored reference's `measured` field (its words before the
/// first parenthesis: "2026-12-15, Intel Xeon, 2 cores, 23.5 GiB").
pub fn stored_when(peer: &Value) -> String {
    peer["measured"]
        .as_str()
        .map(|m| m.split(" (").next().unwrap_or(m).trim().to_string())
        .filter(|m| !m.is_empty())
        .unwrap_or_else(|| "date and machine not recorded".to_string())
}

/// The peer script's figures for `levels`, if `python3 -c "import ngsolve"` works; `None`
/// otherwise (or if the script fails: the stored figures are shown then, labelled so).
fn measure_peer(levels: &[usize]) -> Option<Vec<Value>> {
    let python = std::process::Command::new("python3")
        .args(["-c", "import ngsolve"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .ok()?;
    if !python.success() {
        return None;
    }
    let script = references_dir().join("peers/ngsolve_stokes.py");
    let mut rows = Vec::new();
    for level in levels {
        let out = std::process::Command::new("python3")
            .arg(&script)
            .arg(level.to_string())
            .arg("3")
            .output()
            .ok()?;
        if !out.status.success() {
            return None;
        }
        rows.push(parse_peer_output(&String::from_utf8_lossy(&out.stdout))?);
    }
    Some(rows)
}

/// The JSON object the peer script prints last (`{"level", "assemble_s",
/// "factor_solve_s", …}`).
pub fn parse_peer_output(stdout: &str) -> Option<Value> {
    let v: Value = serde_json::from_str(stdout.lines().rev().find(|l| l.starts_with('{'))?).ok()?;
    (v["assemble_s"].is_number() && v["factor_solve_s"].is_number() && v["level"].is_u64())
        .then_some(v)
}

/// The speed table for the levels both have.
pub fn against_ngsolve(stokes: &SuiteResult) -> Result<SuiteResult, HarnessError> {
    let stored = reference("ngsolve-stokes-q2p1.json")?;
    let levels: Vec<usize> = stored["rows"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| p["level"].as_u64().map(|l| l as usize))
        .filter(|l| {
            stokes
                .rows
                .iter()
                .any(|row| row.get("level").and_then(|x| x.as_u64()) == Some(*l as u64))
        })
        .collect();
    // Only beside a fresh run (one without the `commit` a written report stamps on its
    // results): NGSolve measured today beside our stored times of another day and machine
    // would be no more "the same run" than the stored figures are.
    let fresh = !stokes.meta.contains_key("commit");
    let measured = if fresh { measure_peer(&levels) } else { None };
    let (peer_rows, source) = match measured {
        Some(rows) => (rows, PeerSource::Measured),
        None => (
            stored["rows"].as_array().cloned().unwrap_or_default(),
            PeerSource::Stored(stored_when(&stored)),
        ),
    };
    let mut r = SuiteResult::new("speed-vs-ngsolve");
    for p in &peer_rows {
        let level = p["level"].as_u64().unwrap_or(0) as usize;
        let ours = stokes.rows.iter().find(|row| {
            row.get("mesh").and_then(|m| m.as_str()) == Some("uniform")
                && row.get("level").and_then(|l| l.as_u64()) == Some(level as u64)
        });
        let Some(ours) = ours else { continue };
        let (na, ns) = (
            p["assemble_s"].as_f64().unwrap_or(f64::NAN),
            p["factor_solve_s"].as_f64().unwrap_or(f64::NAN),
        );
        let oa = num(ours, "assemble_s").unwrap_or(f64::NAN);
        let setup = num(ours, "setup_s").unwrap_or(f64::NAN);
        let os = num(ours, "solve_s").unwrap_or(f64::NAN);
        r.push_row(&SpeedRow {
            level,
            ndof: ours["ndof"].clone(),
            ngsolve_assemble_s: na,
            assemble_s: oa,
            setup_s: setup,
            ngsolve_solve_s: ns,
            solve_s: os,
            ngsolve_total_s: na + ns,
            total_s: oa + setup + os,
            speedup: (na + ns) / (oa + setup + os),
        });
    }
    r.set_meta(Meta {
        key_columns: vec!["level"],
        error_columns: Vec::new(),
        time_columns: vec![
            "ngsolve_assemble_s",
            "assemble_s",
            "setup_s",
            "ngsolve_solve_s",
            "solve_s",
            "ngsolve_total_s",
            "total_s",
        ],
        title: "Speed against NGSolve (Stokes, unit square, one thread)".into(),
        description: format!(
            "NGSolve + UMFPACK figures {}, beside this run's `mms-stokes` uniform rows (solver \
             `{}`). Our `assemble_s` is one Jacobian assembly, `setup_s` the once-per-mesh \
             pattern, scatter table and geometry, `solve_s` a fresh factorisation and solve; \
             `total_s` adds all three. `speedup` = NGSolve total / ours (> 1: we are faster). \
             Nothing here is a target and no figure is judged{}.",
            match &source {
                PeerSource::Measured => "measured in this run by \
                    `references/peers/ngsolve_stokes.py` (3 repeats, medians)"
                    .to_string(),
                PeerSource::Stored(when) => format!(
                    "**stored, {when}**, not measured in this run ({}): \
                     `references/ngsolve-stokes-q2p1.json`, {}",
                    if fresh {
                        "`import ngsolve` fails here"
                    } else {
                        "our figures are stored results too, re-rendered"
                    },
                    stored["source"]
                        .as_str()
                        .unwrap_or("no source")
                        .trim_end_matches('.')
                ),
            },
            stokes
                .meta
                .get("solver")
                .and_then(|s| s.as_str())
                .unwrap_or("?"),
            match &source {
                PeerSource::Measured => "",
                PeerSource::Stored(_) => {
                    ": the NGSolve figures are from another day and machine, so the speedup \
                     only orients"
                }
            }
        ),
        ..Meta::default()
    });
    let label = source.label();
    r.meta
        .insert("peer_source".into(), Value::String(label.clone()));
    let mut labels = serde_json::Map::new();
    for c in ["ngsolve_assemble_s", "ngsolve_solve_s", "ngsolve_total_s"] {
        labels.insert(c.into(), Value::String(format!("{c} ({label})")));
    }
    labels.insert(
        "speedup".into(),
        Value::String(match source {
            PeerSource::Measured => "speedup (not judged)".to_string(),
            PeerSource::Stored(_) => "speedup against stored figures (not judged)".to_string(),
        }),
    );
    r.meta.insert("column_labels".into(), Value::Object(labels));
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn stored_figures_are_labelled_with_date_and_machine() {
        let peer = json!({"measured": "2026-12-15, Intel Xeon, 2 cores, 23.5 GiB (shared, noisy)"});
        let when = stored_when(&peer);
        assert_eq!(when, "2026-12-15, Intel Xeon, 2 cores, 23.5 GiB");
        assert_eq!(
            PeerSource::Stored(when).label(),
            "stored, 2026-12-15, Intel Xeon, 2 cores, 23.5 GiB"
        );
        assert_eq!(stored_when(&json!({})), "date and machine not recorded");
    }

    #[test]
    fn peer_output_is_the_last_json_line() {
        let out = "warming up\n{\"level\": 6, \"assemble_s\": 0.1, \"factor_solve_s\": 1.2}\n";
        assert_eq!(parse_peer_output(out).unwrap()["level"], 6);
        assert!(parse_peer_output("Traceback ...").is_none());
    }

    #[test]
    fn the_table_names_where_the_ngsolve_figures_come_from() {
        let mut stokes = SuiteResult::new("mms-stokes");
        // stored results (a commit stamped): the stored NGSolve figures, never a new run
        stokes.meta.insert("commit".into(), json!("fb2ce38"));
        for level in [6, 7] {
            let row = json!({"mesh": "uniform", "level": level, "ndof": 1,
                             "assemble_s": 0.1, "setup_s": 0.1, "solve_s": 1.0});
            stokes.rows.push(row.as_object().unwrap().clone());
        }
        let r = against_ngsolve(&stokes).unwrap();
        let label = r.meta_text("peer_source").unwrap();
        assert!(label.starts_with("stored, 2026-"), "{label}");
        assert!(r
            .description()
            .unwrap()
            .contains("our figures are stored results too"));
        let cols = r.meta["column_labels"]["ngsolve_total_s"].as_str().unwrap();
        assert!(cols.ends_with(&format!("({label})")), "{cols}");
        assert!(r.meta["column_labels"]["speedup"]
            .as_str()
            .unwrap()
            .contains("not judged"));
    }
}
