//! Progress of long commands on stderr: a bar on a terminal; when stderr is piped or redirected
//! (a log file, CI), one plain line per step (at most one a second, and always the last), printed
//! once the command has run for [`QUIET_SECONDS`] (so short commands stay silent). Safe to tick
//! from rayon's threads.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A piped command prints no progress line before it has run this long.
pub const QUIET_SECONDS: f64 = 1.0;

enum Shown {
    Bar(indicatif::ProgressBar),
    Lines,
    Hidden,
}

/// The progress of `total` steps of one kind (`unit`: "ratios", "problems").
pub struct Progress {
    shown: Shown,
    total: u64,
    unit: String,
    done: AtomicU64,
    message: Mutex<String>,
    start: Instant,
    /// Seconds since `start` of the last line printed (piped mode).
    last_line: Mutex<f64>,
}

impl Progress {
    /// A bar if stderr is a terminal, else one line per step.
    pub fn new(total: u64, unit: &str) -> Progress {
        Progress::with(total, unit, std::io::stderr().is_terminal())
    }

    /// `terminal`: a bar; otherwise lines on stderr.
    pub fn with(total: u64, unit: &str, terminal: bool) -> Progress {
        let shown = if terminal {
            // Hidden until the command has run QUIET_SECONDS: a quick command does not flash a bar.
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(total),
                indicatif::ProgressDrawTarget::hidden(),
            );
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{msg:28} [{bar:40}] {pos}/{len} {prefix}, {elapsed} (eta {eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_prefix(unit.to_string());
            Shown::Bar(bar)
        } else {
            Shown::Lines
        };
        Progress {
            shown,
            total,
            unit: unit.into(),
            done: AtomicU64::new(0),
            message: Mutex::new(String::new()),
            start: Instant::now(),
            last_line: Mutex::new(f64::NEG_INFINITY),
        }
    }

    /// Shows nothing.
    pub fn hidden() -> Progress {
        Progress {
            shown: Shown::Hidden,
            total: 0,
            unit: String::new(),
            done: AtomicU64::new(0),
            message: Mutex::new(String::new()),
            start: Instant::now(),
            last_line: Mutex::new(f64::NEG_INFINITY),
        }
    }

    /// What is being computed now (e.g. "parabolic tensile").
    pub fn set_message(&self, message: &str) {
        if let Shown::Bar(b) = &self.shown {
            b.set_message(message.to_string());
        }
        if let Ok(mut m) = self.message.lock() {
            *m = message.to_string();
        }
    }

    /// One step done.
    pub fn step(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        match &self.shown {
            Shown::Bar(b) => {
                if b.is_hidden() && self.start.elapsed().as_secs_f64() >= QUIET_SECONDS {
                    b.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                    b.enable_steady_tick(Duration::from_millis(200));
                }
                b.inc(1)
            }
            Shown::Lines => {
                let t = self.start.elapsed().as_secs_f64();
                let due = self.last_line.lock().map_or(true, |mut last| {
                    let due = t - *last >= 1.0 || done == self.total;
                    if due {
                        *last = t;
                    }
                    due
                });
                if t >= QUIET_SECONDS && due {
                    let eta = t / done as f64 * self.total.saturating_sub(done) as f64;
                    let message = self.message.lock().map(|m| m.clone()).unwrap_or_default();
                    eprintln!(
                        "restube: {message}: {done}/{} {}, {t:.0} s elapsed, about {eta:.0} s to go",
                        self.total, self.unit
                    );
                }
            }
            Shown::Hidden => {}
        }
    }

    /// Clears the bar.
    pub fn finish(&self) {
        if let Shown::Bar(b) = &self.shown {
            b.finish_and_clear();
        }
    }
}
