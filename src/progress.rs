//! What `orient` writes on stderr besides the final error: messages through `tracing`
//! ([`init`]: `-q` errors only, default info, `-v` debug, `-vv` trace; info lines plain, others
//! prefixed `warning:`, `debug:`, `trace:`) and the progress of long work ([`Reporter`], fed
//! by the libraries' `orient_ins::Progress` hooks and the solver's iteration callback).
//!
//! Progress (`ORIENT_PROGRESS`: `auto`, the default, `lines` or `off`; `-q` is `off`): on a
//! terminal an indicatif bar, drawn once a task has run 1 s; otherwise (pipes, CI, `lines`)
//! info lines `COMMAND: TASK  P % (DONE of TOTAL UNIT)` at every 10 % mark and, between the
//! marks, at most one every 2 s (the percentage only goes up), and for a solver (no known
//! total) `COMMAND: iteration K, cost C` at most every 2 s. stdout is never touched: it
//! carries only results.

use std::io::{IsTerminal, Write};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use orient_ba::IterationSummary;
use orient_ins::Progress;
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields, MakeWriter};
use tracing_subscriber::registry::LookupSpan;

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Bar,
    Lines,
    Off,
}

static MODE: OnceLock<Mode> = OnceLock::new();

/// The bar on screen, if any: messages are written above it ([`StderrLine`]).
static BAR: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// A bar appears once its task has run this long.
const BAR_DELAY: Duration = Duration::from_secs(1);
/// Lines mode: at most one line per this interval between the 10 % marks.
const LINE_INTERVAL: Duration = Duration::from_secs(2);

/// Installs the message subscriber (`quiet`: errors only; `verbose` 1: debug, ≥ 2: trace) and
/// decides the progress mode from `quiet`, `ORIENT_PROGRESS` and whether stderr is a terminal.
/// An unknown `ORIENT_PROGRESS` is warned about and treated as `auto`.
pub fn init(quiet: bool, verbose: u8) {
    let level = match (quiet, verbose) {
        (true, _) => Level::ERROR,
        (false, 0) => Level::INFO,
        (false, 1) => Level::DEBUG,
        (false, _) => Level::TRACE,
    };
    let _ = tracing_subscriber::fmt()
        .with_max_level(level)
        .event_format(Plain)
        .with_writer(StderrWriter)
        .try_init();
    let forced = std::env::var("ORIENT_PROGRESS").ok();
    let mode = match forced.as_deref() {
        _ if quiet => Mode::Off,
        Some("off") => Mode::Off,
        Some("lines") => Mode::Lines,
        None | Some("auto") | Some("") => auto_mode(),
        Some(other) => {
            tracing::warn!("ORIENT_PROGRESS={other} is not auto, lines or off; auto used");
            auto_mode()
        }
    };
    let _ = MODE.set(mode);
}

fn auto_mode() -> Mode {
    if std::io::stderr().is_terminal() {
        Mode::Bar
    } else {
        Mode::Lines
    }
}

/// The progress of one command: call [`Reporter::task`] with the libraries' reports,
/// [`Reporter::iteration`] with a solver's; dropping it clears a bar. Each task's time is a
/// debug message when it ends (with progress off too).
pub struct Reporter {
    command: &'static str,
    mode: Mode,
    current: Option<Task>,
}

/// The task on display.
struct Task {
    name: String,
    start: Instant,
    /// Lines mode: the last line's time, 10 % mark and percentage (lines only go up).
    last_line: Instant,
    last_mark: u32,
    last_percent: Option<u32>,
    bar: Option<ProgressBar>,
}

impl Reporter {
    /// The reporter of `command` (the prefix of its lines).
    pub fn new(command: &'static str) -> Self {
        Self {
            command,
            mode: *MODE.get().unwrap_or(&Mode::Off),
            current: None,
        }
    }

    /// Shows one report of a library task.
    pub fn task(&mut self, p: Progress<'_>) {
        let (mode, command) = (self.mode, self.command);
        let task = self.switch_to(p.task);
        let fraction = p.fraction();
        let now = Instant::now();
        match mode {
            Mode::Lines => {
                let mark = (fraction * 10.0).floor() as u32;
                let percent = (100.0 * fraction).round() as u32;
                let due = now.duration_since(task.last_line) >= LINE_INTERVAL;
                if (mark > task.last_mark || due) && task.last_percent.is_none_or(|l| percent > l) {
                    task.last_mark = mark;
                    task.last_line = now;
                    task.last_percent = Some(percent);
                    tracing::info!(
                        "{}: {} {:>3} % ({:.0} of {:.0} {})",
                        command,
                        p.task,
                        percent,
                        p.done,
                        p.total,
                        p.unit
                    );
                }
            }
            Mode::Bar => {
                if task.bar.is_none() && now.duration_since(task.start) >= BAR_DELAY {
                    let template = format!(
                        "{{prefix}}: {{msg}} [{{bar:30}}] {{percent:>3}} % \
                         ({{pos}} of {{len}} {}) {{elapsed}}",
                        p.unit
                    );
                    task.bar = Some(show_bar(command, p.task, &template, task.start));
                }
                if let Some(bar) = &task.bar {
                    bar.set_length(p.total.round().max(1.0) as u64);
                    bar.set_position(p.done.round().max(0.0) as u64);
                }
            }
            Mode::Off => {}
        }
    }

    /// Shows one iteration of a solver (its number and cost: the total is not known).
    pub fn iteration(&mut self, it: &IterationSummary) {
        let (mode, command) = (self.mode, self.command);
        let task = self.switch_to("adjustment");
        let now = Instant::now();
        let message = format!("iteration {}, cost {:.6e}", it.iteration, it.cost);
        match mode {
            Mode::Lines => {
                if now.duration_since(task.last_line) >= LINE_INTERVAL {
                    task.last_line = now;
                    tracing::info!("{command}: {message}");
                }
            }
            Mode::Bar => {
                if task.bar.is_none() && now.duration_since(task.start) >= BAR_DELAY {
                    task.bar = Some(show_bar(
                        command,
                        "",
                        "{prefix}: {spinner} {msg} {elapsed}",
                        task.start,
                    ));
                }
                if let Some(bar) = &task.bar {
                    bar.set_message(message);
                    bar.tick();
                }
            }
            Mode::Off => {}
        }
    }

    /// The task `name`, started now if it is not the current one (the current one ends).
    fn switch_to(&mut self, name: &str) -> &mut Task {
        if self.current.as_ref().is_some_and(|t| t.name != name) {
            self.end_task();
        }
        self.current.get_or_insert_with(|| {
            let now = Instant::now();
            Task {
                name: name.to_string(),
                start: now,
                last_line: now,
                last_mark: 0,
                last_percent: None,
                bar: None,
            }
        })
    }

    fn end_task(&mut self) {
        if let Some(task) = self.current.take() {
            if let Some(bar) = task.bar {
                bar.finish_and_clear();
                *BAR.lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner) = None;
            }
            tracing::debug!(
                "{}: {} took {:.2} s",
                self.command,
                task.name,
                task.start.elapsed().as_secs_f64()
            );
        }
    }
}

impl Drop for Reporter {
    fn drop(&mut self) {
        self.end_task();
    }
}

/// A bar on stderr with `template` for a task started at `start`, registered so that
/// messages are written above it.
fn show_bar(command: &'static str, message: &str, template: &str, start: Instant) -> ProgressBar {
    let style = ProgressStyle::with_template(template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    let bar = ProgressBar::new(1)
        .with_style(style)
        .with_prefix(command)
        .with_message(message.to_string())
        .with_elapsed(start.elapsed());
    bar.enable_steady_tick(Duration::from_millis(200));
    *BAR.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(bar.clone());
    bar
}

/// The message format: the fields as `tracing` formats them (the message, then `key=value`),
/// after `warning: ` / `error: ` / `debug: ` / `trace: `; info lines without prefix.
struct Plain;

impl<S, N> FormatEvent<S, N> for Plain
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> std::fmt::Result {
        let prefix = match *event.metadata().level() {
            Level::ERROR => "error: ",
            Level::WARN => "warning: ",
            Level::INFO => "",
            Level::DEBUG => "debug: ",
            Level::TRACE => "trace: ",
        };
        write!(writer, "{prefix}")?;
        ctx.field_format().format_fields(writer.by_ref(), event)?;
        writeln!(writer)
    }
}

/// Messages go to stderr, one whole line at a time, above the bar when one is shown.
struct StderrWriter;

impl<'a> MakeWriter<'a> for StderrWriter {
    type Writer = StderrLine;

    fn make_writer(&'a self) -> Self::Writer {
        StderrLine(Vec::new())
    }
}

/// One formatted message, written out when dropped.
struct StderrLine(Vec<u8>);

impl Write for StderrLine {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Drop for StderrLine {
    fn drop(&mut self) {
        let write = || {
            let _ = std::io::stderr().lock().write_all(&self.0);
        };
        let bar = BAR
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone();
        match bar {
            Some(bar) => bar.suspend(write),
            None => write(),
        }
    }
}
