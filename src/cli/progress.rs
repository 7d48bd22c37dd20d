//! Rendering run events: indicatif bars (an overall bar plus one per running instance)
//! on a terminal, plain lines otherwise.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::cli::err_line;
use crate::engine::{Event, Observer};

/// Bars on a terminal.
pub(crate) struct Bars {
    multi: MultiProgress,
    overall: ProgressBar,
    running: Mutex<HashMap<String, ProgressBar>>,
}

impl Bars {
    pub(crate) fn new() -> Bars {
        let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
        let overall = multi.add(ProgressBar::new(0));
        overall.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        overall.enable_steady_tick(Duration::from_millis(200));
        Bars {
            multi,
            overall,
            running: Mutex::new(HashMap::new()),
        }
    }

    fn finish_one(&self, instance: &str) {
        if let Some(bar) = self.running.lock().expect("bars lock").remove(instance) {
            bar.finish_and_clear();
            self.multi.remove(&bar);
        }
        self.overall.inc(1);
    }

    pub(crate) fn finish(&self) {
        self.overall.finish_and_clear();
    }
}

impl Observer for Bars {
    fn on_event(&self, event: &Event<'_>) {
        match *event {
            Event::Planned { total } => self.overall.set_length(total as u64),
            Event::Cached { .. } => self.overall.inc(1),
            Event::Started { instance } => {
                let bar = self.multi.add(ProgressBar::new_spinner());
                bar.set_style(
                    ProgressStyle::with_template("  {spinner} {prefix} {wide_bar} {pos}/{len}")
                        .expect("valid template"),
                );
                bar.set_prefix(instance.to_string());
                bar.enable_steady_tick(Duration::from_millis(120));
                self.running
                    .lock()
                    .expect("bars lock")
                    .insert(instance.to_string(), bar);
            }
            Event::Progress {
                instance,
                done,
                total,
            } => {
                if let Some(bar) = self.running.lock().expect("bars lock").get(instance) {
                    bar.set_length(total);
                    bar.set_position(done);
                }
            }
            Event::Finished { instance, elapsed } => {
                self.multi
                    .println(format!(
                        "   finished {instance} in {:.2}s",
                        elapsed.as_secs_f64()
                    ))
                    .ok();
                self.finish_one(instance);
            }
            Event::Failed { instance, error } => {
                let error = crate::process::secrets::redact(error);
                self.multi
                    .println(format!("     FAILED {instance}: {error}"))
                    .ok();
                self.finish_one(instance);
            }
            Event::Skipped { instance, because } => {
                self.multi
                    .println(format!("    skipped {instance} (input `{because}` failed)"))
                    .ok();
                self.overall.inc(1);
            }
            Event::Warning { message } => {
                let message = crate::process::secrets::redact(message);
                self.multi.println(format!("warning: {message}")).ok();
            }
        }
    }
}

/// One line per event, for logs and pipes.
pub(crate) struct Lines {
    pub(crate) verbose: bool,
}

impl Observer for Lines {
    fn on_event(&self, event: &Event<'_>) {
        match *event {
            Event::Planned { total } => {
                if self.verbose {
                    err_line(&format!("    planned {total} instances"));
                }
            }
            Event::Cached { instance } => {
                if self.verbose {
                    err_line(&format!("     cached {instance}"));
                }
            }
            Event::Started { instance } => err_line(&format!("    running {instance}")),
            Event::Progress { .. } => {}
            Event::Finished { instance, elapsed } => {
                err_line(&format!(
                    "   finished {instance} in {:.2}s",
                    elapsed.as_secs_f64()
                ));
            }
            Event::Failed { instance, error } => {
                err_line(&format!("     FAILED {instance}: {error}"))
            }
            Event::Skipped { instance, because } => {
                err_line(&format!(
                    "    skipped {instance} (input `{because}` failed)"
                ));
            }
            Event::Warning { message } => err_line(&format!("warning: {message}")),
        }
    }
}
