//! Progress of a long run on stderr.
//!
//! On a terminal: an indicatif bar with the elapsed time and indicatif's estimate of the
//! time left. Anywhere else (CI, `nohup`, a pipe) indicatif draws nothing, so a background
//! thread prints one line at least every [`LINE_INTERVAL`] instead: the run's name, how far
//! it is, the suite's own message (level, time step, simulated time), the elapsed time and
//! the estimated time left; and one line when it ends. A level-7 MMS solve or a DFG 2D-2
//! run takes minutes without an increment, so the lines are timed, not driven by progress.
//!
//! The work is counted in units the suite chooses: a suite whose levels cost 4× more each
//! counts a level as 4^level units, so that the estimate (elapsed × left / done) is not
//! fooled by the cheap coarse levels.

use std::io::IsTerminal;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The longest silence on a non-terminal stderr while a run is going.
pub const LINE_INTERVAL: Duration = Duration::from_secs(30);

/// A plain indicatif bar on stderr (drawn on a terminal only), for callers that set their
/// own style (the scene runner).
pub fn terminal_bar(len: u64, name: &str) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::new(len);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>14} [{bar:30}] {percent:>3}% {elapsed_precise} (ETA {eta}) {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb.set_prefix(name.to_string());
    pb
}

/// The progress of one run; cloning shares it. The lines stop when the last clone is
/// dropped or [`Progress::finish_and_clear`] is called.
#[derive(Clone)]
pub struct Progress {
    handle: Arc<Handle>,
}

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self.handle.shared.state.lock().expect("progress state");
        write!(f, "Progress({}: {}/{})", s.name, s.pos, s.len)
    }
}

struct Handle {
    shared: Arc<Shared>,
    /// Drawn on a terminal only.
    bar: Option<indicatif::ProgressBar>,
    ticker: Mutex<Option<JoinHandle<()>>>,
}

struct Shared {
    state: Mutex<State>,
    wake: Condvar,
    out: Output,
}

struct State {
    name: String,
    pos: u64,
    len: u64,
    message: String,
    started: Instant,
    finished: bool,
}

/// Where the lines go: stderr, or a buffer (tests).
enum Output {
    Silent,
    Stderr,
    Buffer(Mutex<Vec<String>>),
}

impl Output {
    fn line(&self, text: String) {
        match self {
            Output::Silent => {}
            Output::Stderr => eprintln!("{text}"),
            Output::Buffer(b) => b.lock().expect("progress buffer").push(text),
        }
    }
}

/// `75 s` → `1m15s`.
pub fn duration_text(secs: f64) -> String {
    if !secs.is_finite() {
        return "?".into();
    }
    let s = secs.round() as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, (s % 3600) / 60),
    }
}

impl State {
    /// `[mms-stokes] 40 % · uniform level 5 · elapsed 1m02s, about 1m33s left`.
    fn line(&self) -> String {
        let elapsed = self.started.elapsed().as_secs_f64();
        let fraction = if self.len > 0 {
            (self.pos as f64 / self.len as f64).min(1.0)
        } else {
            0.0
        };
        let left = if self.pos > 0 && self.pos < self.len {
            format!(
                "about {} left",
                duration_text(elapsed * (self.len - self.pos) as f64 / self.pos as f64)
            )
        } else if self.pos >= self.len && self.len > 0 {
            "finishing".to_string()
        } else {
            "time left not known yet".to_string()
        };
        let mut parts = vec![format!("[{}] {:.0} %", self.name, 100.0 * fraction)];
        if !self.message.is_empty() {
            parts.push(self.message.clone());
        }
        parts.push(format!("elapsed {}, {left}", duration_text(elapsed)));
        parts.join(" · ")
    }
}

impl Progress {
    /// The progress of `len` units of work named `name`: a bar on a terminal, timed lines
    /// otherwise.
    pub fn new(name: &str, len: u64) -> Self {
        if std::io::stderr().is_terminal() {
            let bar = terminal_bar(len, name);
            Self::build(name, len, Some(bar), Output::Stderr, None)
        } else {
            Self::build(name, len, None, Output::Stderr, Some(LINE_INTERVAL))
        }
    }

    /// No bar and no lines (a caller that reports its own progress, or none).
    pub fn hidden() -> Self {
        Self::build("", 0, None, Output::Silent, None)
    }

    /// Lines into a buffer every `interval`, as on a non-terminal stderr (for tests).
    pub fn to_buffer(name: &str, len: u64, interval: Duration) -> Self {
        Self::build(
            name,
            len,
            None,
            Output::Buffer(Mutex::new(Vec::new())),
            Some(interval),
        )
    }

    fn build(
        name: &str,
        len: u64,
        bar: Option<indicatif::ProgressBar>,
        out: Output,
        interval: Option<Duration>,
    ) -> Self {
        let shared = Arc::new(Shared {
            state: Mutex::new(State {
                name: name.to_string(),
                pos: 0,
                len,
                message: String::new(),
                started: Instant::now(),
                finished: false,
            }),
            wake: Condvar::new(),
            out,
        });
        let ticker = interval.map(|every| {
            let shared = Arc::clone(&shared);
            std::thread::spawn(move || {
                let mut state = shared.state.lock().expect("progress state");
                loop {
                    let (s, timeout) = shared
                        .wake
                        .wait_timeout_while(state, every, |s| !s.finished)
                        .expect("progress state");
                    state = s;
                    if state.finished {
                        return;
                    }
                    if timeout.timed_out() {
                        shared.out.line(state.line());
                    }
                }
            })
        });
        Self {
            handle: Arc::new(Handle {
                shared,
                bar,
                ticker: Mutex::new(ticker),
            }),
        }
    }

    fn update(&self, f: impl FnOnce(&mut State)) {
        let mut s = self.handle.shared.state.lock().expect("progress state");
        f(&mut s);
    }

    /// What is being done now (level, time step, simulated time, …).
    pub fn set_message(&self, message: impl Into<String>) {
        let message = message.into();
        if let Some(bar) = &self.handle.bar {
            bar.set_message(message.clone());
        }
        self.update(|s| s.message = message);
    }

    /// `units` more of the work are done.
    pub fn inc(&self, units: u64) {
        if let Some(bar) = &self.handle.bar {
            bar.inc(units);
        }
        self.update(|s| s.pos += units);
    }

    /// A line above the bar (on a terminal) or on stderr (otherwise).
    pub fn println(&self, line: impl AsRef<str>) {
        match &self.handle.bar {
            Some(bar) => bar.println(line.as_ref()),
            None => self.handle.shared.out.line(line.as_ref().to_string()),
        }
    }

    /// Ends the bar and the lines, with one last line where there is no bar.
    pub fn finish_and_clear(&self) {
        self.handle.finish(true);
    }

    /// The lines written so far (only for [`Progress::to_buffer`]).
    pub fn lines(&self) -> Vec<String> {
        match &self.handle.shared.out {
            Output::Buffer(b) => b.lock().expect("progress buffer").clone(),
            _ => Vec::new(),
        }
    }
}

impl Handle {
    /// Stops the bar and the lines; `announce`: with the closing line (not when the run
    /// is dropped on an error).
    fn finish(&self, announce: bool) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        let ticker = self.ticker.lock().expect("progress ticker").take();
        {
            let mut s = self.shared.state.lock().expect("progress state");
            if s.finished {
                return;
            }
            s.finished = true;
            if announce && self.bar.is_none() {
                let done = format!(
                    "[{}] done in {}",
                    s.name,
                    duration_text(s.started.elapsed().as_secs_f64())
                );
                self.shared.out.line(done);
            }
        }
        self.shared.wake.notify_all();
        if let Some(t) = ticker {
            let _ = t.join();
        }
    }
}

impl Drop for Handle {
    fn drop(&mut self) {
        self.finish(false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timed_lines_say_how_far_and_how_long() {
        let p = Progress::to_buffer("suite", 4, Duration::from_millis(40));
        p.set_message("level 3");
        p.inc(1);
        std::thread::sleep(Duration::from_millis(150));
        let lines = p.lines();
        assert!(lines.len() >= 2, "{lines:?}");
        assert!(
            lines[0].starts_with("[suite] 25 % · level 3 · elapsed "),
            "{lines:?}"
        );
        assert!(lines[0].contains(" left"), "{lines:?}");
        p.inc(3);
        p.finish_and_clear();
        let n = p.lines().len();
        let last = p.lines().last().cloned().unwrap();
        assert!(last.starts_with("[suite] done in "), "{last}");
        // no line after the end
        std::thread::sleep(Duration::from_millis(100));
        assert_eq!(p.lines().len(), n);
    }

    #[test]
    fn no_estimate_before_the_first_unit_and_durations_read_well() {
        let p = Progress::to_buffer("s", 10, Duration::from_millis(20));
        std::thread::sleep(Duration::from_millis(70));
        assert!(
            p.lines()[0].contains("time left not known yet"),
            "{:?}",
            p.lines()
        );
        assert_eq!(duration_text(5.2), "5s");
        assert_eq!(duration_text(75.0), "1m15s");
        assert_eq!(duration_text(7300.0), "2h01m");
    }
}
