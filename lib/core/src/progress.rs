//! Progress on stderr for long runs (issue 21 item 6): a tool that has read records for more
//! than a second says how far it is, on one line rewritten in place, only when stderr is a
//! terminal (a pipe, a log file or CI stays quiet, so goldens and logs are unchanged).
//!
//! One place serves every tool: [`crate::cli::run`] turns it on, the stream reader ticks it
//! every few thousand lines, and the line is cleared before the tool's own messages and at
//! its end. `IMUTRAJ_PROGRESS=0` turns it off on a terminal; `=1` turns it on anywhere.

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Nothing is shown during the first second of a run.
const QUIET_FOR: Duration = Duration::from_secs(1);
/// At most this often.
const EVERY: Duration = Duration::from_millis(500);
/// The reader ticks once per this many lines.
pub const TICK_LINES: usize = 8192;

struct State {
    tool: &'static str,
    start: Instant,
    last: Option<Instant>,
    shown: bool,
}

static ON: AtomicBool = AtomicBool::new(false);
static STATE: Mutex<Option<State>> = Mutex::new(None);

/// Whether progress is shown: `IMUTRAJ_PROGRESS` (`0`/`1`) or else whether stderr is a terminal.
pub fn wanted(env: Option<&str>, terminal: bool) -> bool {
    match env {
        Some("0") => false,
        Some("1") => true,
        _ => terminal,
    }
}

/// Turn progress on for `tool` if [`wanted`].
pub fn start(tool: &'static str) {
    let env = std::env::var("IMUTRAJ_PROGRESS").ok();
    if wanted(env.as_deref(), std::io::stderr().is_terminal())
        && let Ok(mut s) = STATE.lock()
    {
        *s = Some(State { tool, start: Instant::now(), last: None, shown: false });
        ON.store(true, Ordering::Relaxed);
    }
}

/// The progress line: `tool: INPUT: N records read (S s)`.
pub fn line(tool: &str, input: &str, records: usize, elapsed: Duration) -> String {
    format!("{tool}: {input}: {records} records read ({:.0} s)", elapsed.as_secs_f64())
}

/// Whether a line is due at `now` (quiet for the first second, then every half second).
fn due(start: Instant, last: Option<Instant>, now: Instant) -> bool {
    now.duration_since(start) >= QUIET_FOR && last.is_none_or(|l| now.duration_since(l) >= EVERY)
}

/// Called by the reader every [`TICK_LINES`] lines.
pub fn tick(input: &str, records: usize) {
    if !ON.load(Ordering::Relaxed) {
        return;
    }
    let Ok(mut g) = STATE.lock() else { return };
    let Some(s) = g.as_mut() else { return };
    let now = Instant::now();
    if due(s.start, s.last, now) {
        let mut e = std::io::stderr().lock();
        // Ends at column 0, so a warning printed next overwrites it instead of running on.
        let _ = write!(e, "\x1b[K{}\r", line(s.tool, input, records, now.duration_since(s.start)));
        let _ = e.flush();
        (s.last, s.shown) = (Some(now), true);
    }
}

/// Clear the progress line (before a message, and at the end of the run).
pub fn clear() {
    if !ON.load(Ordering::Relaxed) {
        return;
    }
    if let Ok(mut g) = STATE.lock()
        && let Some(s) = g.as_mut()
        && s.shown
    {
        let _ = write!(std::io::stderr().lock(), "\x1b[K");
        s.shown = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shown_on_a_terminal_unless_turned_off() {
        assert!(wanted(None, true));
        assert!(!wanted(None, false));
        assert!(!wanted(Some("0"), true));
        assert!(wanted(Some("1"), false));
        assert!(wanted(Some("yes"), true) && !wanted(Some("yes"), false));
    }

    #[test]
    fn quiet_for_a_second_then_every_half_second() {
        let t0 = Instant::now();
        let at = |ms| t0 + Duration::from_millis(ms);
        assert!(!due(t0, None, at(999)));
        assert!(due(t0, None, at(1000)));
        assert!(!due(t0, Some(at(1000)), at(1499)));
        assert!(due(t0, Some(at(1000)), at(1500)));
    }

    #[test]
    fn line_names_tool_input_and_count() {
        assert_eq!(
            line("orient", "<stdin>", 16384, Duration::from_millis(2400)),
            "orient: <stdin>: 16384 records read (2 s)"
        );
    }
}
