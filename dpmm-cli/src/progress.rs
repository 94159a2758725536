//! Progress of the phases of a command (reading, sampling, summaries,
//! plots) on stderr: an `indicatif` bar with ETA on a terminal, one line per
//! percent (`sampling: 37%`) when stderr is a file or a pipe, nothing with
//! `--quiet`.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// How progress is shown.
enum Mode {
    Hidden,
    Bar(indicatif::ProgressBar),
    /// The last percentage printed (`u64::MAX`: none yet), locked while a
    /// line is printed so lines from several threads stay in order.
    Lines {
        last_percent: Mutex<u64>,
    },
}

/// The progress of one phase of `total` steps.
pub struct Phase {
    name: String,
    total: AtomicU64,
    mode: Mode,
}

impl Phase {
    /// A phase called `name` of `total` steps (`unit` names a step on the bar).
    #[must_use]
    pub fn new(name: &str, total: u64, unit: &str, quiet: bool) -> Self {
        let mode = if quiet {
            Mode::Hidden
        } else if std::io::stderr().is_terminal() {
            let bar = indicatif::ProgressBar::new(total);
            let style = indicatif::ProgressStyle::with_template(&format!(
                "{name:>10} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} {unit} ({{per_sec}}, ETA {{eta}})"
            ))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            bar.set_style(style);
            Mode::Bar(bar)
        } else {
            Mode::Lines {
                last_percent: Mutex::new(u64::MAX),
            }
        };
        Self {
            name: name.to_string(),
            total: AtomicU64::new(total),
            mode,
        }
    }

    /// The phase has `total` steps after all (known once it has started).
    pub fn set_total(&self, total: u64) {
        self.total.store(total, Ordering::Relaxed);
        // Lines: the next one printed is the first above every earlier one
        // (a total that grows never makes the percentage go back).
        if let Mode::Bar(bar) = &self.mode {
            bar.set_length(total);
        }
    }

    /// `done` of the phase's steps are done.
    pub fn set(&self, done: u64) {
        match &self.mode {
            Mode::Hidden => {}
            Mode::Bar(bar) => bar.set_position(done),
            Mode::Lines { last_percent } => {
                let total = self.total.load(Ordering::Relaxed);
                let pct = if total == 0 {
                    100
                } else {
                    (u128::from(done.min(total)) * 100 / u128::from(total)) as u64
                };
                // Monotone even when called from several threads: print a
                // percentage only when it is above every one printed, under
                // the lock so that the lines come out in order.
                let mut last = last_percent.lock().unwrap_or_else(|e| e.into_inner());
                if *last == u64::MAX || pct > *last {
                    *last = pct;
                    eprintln!("{}: {pct}%", self.name);
                }
            }
        }
    }

    /// The phase is over.
    pub fn finish(&self) {
        self.set(self.total.load(Ordering::Relaxed));
        if let Mode::Bar(bar) = &self.mode {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentages_never_exceed_100_and_handle_empty_phases() {
        let p = Phase {
            name: "x".into(),
            total: AtomicU64::new(0),
            mode: Mode::Lines {
                last_percent: Mutex::new(u64::MAX),
            },
        };
        p.set(5);
        p.finish();
        let p = Phase {
            name: "x".into(),
            total: AtomicU64::new(u64::MAX),
            mode: Mode::Lines {
                last_percent: Mutex::new(u64::MAX),
            },
        };
        p.set(u64::MAX / 2);
        if let Mode::Lines { last_percent } = &p.mode {
            assert_eq!(*last_percent.lock().unwrap(), 49);
        }
        // A larger total: 30% is below the 49% printed, so nothing until 60%.
        p.set_total(10);
        p.set(3);
        if let Mode::Lines { last_percent } = &p.mode {
            assert_eq!(*last_percent.lock().unwrap(), 49);
        }
        p.set(6);
        if let Mode::Lines { last_percent } = &p.mode {
            assert_eq!(*last_percent.lock().unwrap(), 60);
        }
    }
}
