//! The report's header: where and with what a run happened.

use std::path::Path;
use std::process::Command;

/// Where and with what a run happened: the report header.
///
/// Timings mean nothing without the machine and the build, and a regression hunt starts
/// from the commit, so all of it is on the first screen of the report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunInfo {
    /// CPU model from /proc/cpuinfo.
    pub cpu_model: Option<String>,
    /// Cores this process may use.
    pub cores: Option<usize>,
    /// Total memory in bytes (/proc/meminfo).
    pub memory_bytes: Option<u64>,
    /// `rustc --version` of the compiler that built the harness.
    pub rustc: Option<String>,
    /// e.g. `opt-level 3, debug assertions off`.
    pub build: Option<String>,
    /// `git rev-parse --short HEAD`.
    pub commit: Option<String>,
    /// Tracked files modified against the commit.
    pub dirty: Option<bool>,
    /// UTC, `YYYY-MM-DD HH:MM UTC`.
    pub date: Option<String>,
    /// Free-text lines, e.g. which BLAS UMFPACK used.
    pub notes: Vec<String>,
}

impl RunInfo {
    /// Gathers everything for the current directory's git checkout.
    pub fn collect() -> Self {
        Self::collect_in(Path::new("."))
    }

    /// Gathers everything, with the commit of the git checkout at `repo`.
    pub fn collect_in(repo: &Path) -> Self {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let cpu_model = cpuinfo
            .lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string());
        let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
        let memory_bytes = meminfo
            .lines()
            .find(|l| l.starts_with("MemTotal:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb * 1024);
        let git = |args: &[&str]| -> Option<String> {
            let out = Command::new("git")
                .arg("-C")
                .arg(repo)
                .args(args)
                .output()
                .ok()?;
            out.status
                .success()
                .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
        };
        let commit = git(&["rev-parse", "--short", "HEAD"]).filter(|s| !s.is_empty());
        let dirty = commit
            .as_ref()
            .and_then(|_| git(&["status", "--porcelain", "--untracked-files=no"]))
            .map(|s| !s.is_empty());
        let rustc = option_env!("EULERFSI_RUSTC_VERSION")
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .or_else(|| {
                let out = Command::new("rustc").arg("--version").output().ok()?;
                out.status
                    .success()
                    .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
            });
        let opt = option_env!("EULERFSI_OPT_LEVEL").unwrap_or("?");
        let build = Some(format!(
            "opt-level {opt}, debug assertions {}",
            if cfg!(debug_assertions) { "on" } else { "off" }
        ));
        Self {
            cpu_model,
            cores: std::thread::available_parallelism().ok().map(|n| n.get()),
            memory_bytes,
            rustc,
            build,
            commit,
            dirty,
            date: Some(utc_now()),
            notes: Vec::new(),
        }
    }

    /// Adds a free-text line to the header.
    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }

    /// `AMD EPYC, 2 cores, 23.5 GiB`.
    pub fn machine(&self) -> String {
        let mut parts = vec![self
            .cpu_model
            .clone()
            .unwrap_or_else(|| "unknown CPU".into())];
        if let Some(c) = self.cores {
            parts.push(format!("{c} core{}", if c == 1 { "" } else { "s" }));
        }
        if let Some(m) = self.memory_bytes {
            parts.push(format!("{:.1} GiB", m as f64 / (1u64 << 30) as f64));
        }
        parts.join(", ")
    }

    /// `51cdd51`, `51cdd51 (dirty)` or `unknown`.
    pub fn commit_text(&self) -> String {
        match (&self.commit, self.dirty) {
            (Some(c), Some(true)) => format!("{c} (dirty)"),
            (Some(c), _) => c.clone(),
            (None, _) => "unknown".to_string(),
        }
    }

    /// Puts this run's commit, machine and date into the result's meta where it has none,
    /// so that the result says where and when it was obtained wherever it is read later
    /// (a report's stored results, a `verify --json` file merged with `report --with`).
    pub fn stamp(&self, result: &mut crate::results::SuiteResult) {
        for (key, value) in [
            ("commit", self.commit.as_ref().map(|_| self.commit_text())),
            ("machine", Some(self.machine())),
            ("date", self.date.clone()),
        ] {
            if let Some(v) = value {
                result
                    .meta
                    .entry(key.to_string())
                    .or_insert(serde_json::Value::String(v));
            }
        }
    }
}

/// Now, in UTC, without a date library: civil-from-days (H. Hinnant's algorithm).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02} UTC",
        rem / 3600,
        (rem % 3600) / 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn info_texts() {
        let info = RunInfo {
            cpu_model: Some("AMD EPYC".into()),
            cores: Some(2),
            memory_bytes: Some(24 << 30),
            commit: Some("abc1234".into()),
            dirty: Some(true),
            ..RunInfo::default()
        };
        assert_eq!(info.machine(), "AMD EPYC, 2 cores, 24.0 GiB");
        assert_eq!(info.commit_text(), "abc1234 (dirty)");
        let d = utc_now();
        assert_eq!(d.len(), "2026-01-01 00:00 UTC".len(), "{d}");
    }

    #[test]
    fn stamp_fills_what_a_result_lacks_and_keeps_what_it_has() {
        let info = RunInfo {
            cpu_model: Some("AMD EPYC".into()),
            cores: Some(2),
            commit: Some("abc1234".into()),
            dirty: Some(false),
            date: Some("2026-12-25 13:37 UTC".into()),
            ..RunInfo::default()
        };
        let mut r = crate::results::SuiteResult::new("scaling");
        r.meta.insert("commit".into(), "fb2ce38".into());
        info.stamp(&mut r);
        assert_eq!(r.meta_text("commit").as_deref(), Some("fb2ce38"));
        assert_eq!(r.meta_text("machine").as_deref(), Some("AMD EPYC, 2 cores"));
        assert_eq!(r.meta_text("date").as_deref(), Some("2026-12-25 13:37 UTC"));
    }
}
