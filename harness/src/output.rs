//! What the binary writes outside the solver: the terminal (stdout that may be a closed
//! pipe or a full disk), the output folder of a run (its own old files cleared, the scene
//! file never overwritten, symlinks never followed), and the signals that stop a run
//! (SIGINT, SIGTERM: the run ends between steps with its files finished).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::Arc;

/// Stdout was closed by its reader (`eulerfsi compare … | head -1`): not an error, the
/// command ends quietly with exit 0.
#[derive(Debug, thiserror::Error)]
#[error("stdout closed")]
pub struct BrokenPipe;

/// Writes `text` to stdout. A closed pipe is [`BrokenPipe`]; any other failure (a full
/// disk: `eulerfsi scenes > /dev/full`) an error naming stdout. `println!` would panic on
/// both.
pub fn print(text: &str) -> Result<(), Box<dyn std::error::Error>> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| -> Box<dyn std::error::Error> {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                Box::new(BrokenPipe)
            } else {
                format!("cannot write to stdout: {e}").into()
            }
        })
}

/// Whether an error (or one of its causes) is a closed stdout.
pub fn is_broken_pipe(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut cur = Some(e);
    while let Some(err) = cur {
        if err.is::<BrokenPipe>() {
            return true;
        }
        cur = err.source();
    }
    false
}

/// Whether `file` (a name in the output folder) is one of the files a run of the scene
/// `name` writes: `NAME.pvd`, `NAME_00000.vtu`…, `NAME.csv`, `NAME.json`, `NAME.checkpoint`
/// and the `.tmp` files of their atomic rewrites.
pub fn is_run_file(name: &str, file: &str) -> bool {
    let file = file.strip_suffix(".tmp").unwrap_or(file);
    let Some(rest) = file.strip_prefix(name) else {
        return false;
    };
    if [".pvd", ".csv", ".json", ".checkpoint", "-interfaces.json"].contains(&rest) {
        return true;
    }
    rest.strip_prefix('_')
        .and_then(|r| r.strip_suffix(".vtu"))
        .is_some_and(|n| n.len() >= 5 && n.bytes().all(|b| b.is_ascii_digit()))
}

/// Makes `out` ready for a run of the scene `name`: created if missing; the files of an
/// earlier run of the same scene removed (a symlink among them is removed itself, never
/// followed), so no stale `.vtu` stays beside the new `.pvd`; and refused when a file the
/// run writes would be the scene file itself (`run d/s.json --out d`) or `keep` (a
/// checkpoint the run starts from). Other files in `out` are left alone.
pub fn prepare_out_dir(
    out: &Path,
    name: &str,
    scene_file: Option<&Path>,
    keep: Option<&Path>,
) -> Result<(), String> {
    std::fs::create_dir_all(out)
        .map_err(|e| format!("--out {}: cannot create: {e}", out.display()))?;
    let dir = out
        .canonicalize()
        .map_err(|e| format!("--out {}: {e}", out.display()))?;
    let same = |p: &Path, f: &Path| {
        // the scene's own path, not where a symlink at it points
        let parent = p.parent().filter(|d| !d.as_os_str().is_empty());
        let parent = parent.map_or_else(|| Path::new(".").canonicalize(), Path::canonicalize);
        matches!(parent, Ok(d) if d == dir && p.file_name() == f.file_name())
    };
    let entries = std::fs::read_dir(&dir).map_err(|e| format!("--out {}: {e}", out.display()))?;
    let mut stale: Vec<PathBuf> = Vec::new();
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(file) = file.to_str() else { continue };
        if !is_run_file(name, file) {
            continue;
        }
        let path = dir.join(file);
        for (what, p) in [
            ("the scene file", scene_file),
            ("the checkpoint to start from", keep),
        ] {
            if let Some(p) = p {
                if same(p, &path) {
                    return Err(format!(
                        "--out {}: the run of `{name}` writes {file}, which is {what} {}; choose another --out",
                        out.display(),
                        p.display()
                    ));
                }
            }
        }
        stale.push(path);
    }
    for (what, p) in [
        ("the scene file", scene_file),
        ("the checkpoint to start from", keep),
    ] {
        // a file the run will create (not there yet) can still be the scene: same folder
        // and a run file's name
        if let Some(p) = p {
            let f = p.file_name().and_then(|f| f.to_str()).unwrap_or("");
            if is_run_file(name, f) && same(p, &dir.join(f)) {
                return Err(format!(
                    "--out {}: the run of `{name}` writes {f}, which is {what} {}; choose another --out",
                    out.display(),
                    p.display()
                ));
            }
        }
    }
    for path in stale {
        // remove_file removes a symlink itself, not its target
        std::fs::remove_file(&path).map_err(|e| {
            format!(
                "--out {}: cannot remove the old {}: {e}",
                out.display(),
                path.display()
            )
        })?;
    }
    Ok(())
}

/// The signal that asked the run to stop (0: none yet). Set by the handlers of
/// [`catch_stop_signals`], read between steps.
static STOP: AtomicI32 = AtomicI32::new(0);

/// SIGINT and SIGTERM no longer kill the process: the first one is recorded and the run
/// ends after its current step with its files finished (status "interrupted"); a second
/// one ends the process at once (exit 130 or 143, as the shell reports a killed job).
pub fn catch_stop_signals() -> Result<(), std::io::Error> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    for sig in [SIGINT, SIGTERM] {
        let flag = Arc::new(std::sync::atomic::AtomicBool::new(false));
        // registered first, so it runs before the flag below is set: a second signal of
        // this kind exits at once
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&flag))?;
        signal_hook::flag::register(sig, flag)?;
        // SAFETY: the action only stores into an atomic, which is async-signal-safe.
        unsafe {
            signal_hook::low_level::register(sig, move || {
                let _ = STOP.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst);
            })?;
        }
    }
    Ok(())
}

/// The signal that asked the run to stop, if one did.
pub fn stop_requested() -> Option<i32> {
    match STOP.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The exit code of a run stopped by `signal`: 128 + its number (SIGINT 130, SIGTERM 143).
pub fn exit_code_of_signal(signal: i32) -> u8 {
    (128 + signal).clamp(0, 255) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_run_files_are_recognised_and_nothing_else() {
        for f in [
            "s.pvd",
            "s.csv",
            "s.json",
            "s.json.tmp",
            "s.pvd.tmp",
            "s_00000.vtu",
            "s_12345.vtu",
            "s.checkpoint",
        ] {
            assert!(is_run_file("s", f), "{f}");
        }
        for f in [
            "s.toml",
            "s_1.vtu",
            "s_abcde.vtu",
            "st.csv",
            "other.csv",
            "s.vtu",
            "s",
        ] {
            assert!(!is_run_file("s", f), "{f}");
        }
    }
}
