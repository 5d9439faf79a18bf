//! Progress of long work: what a library function reports to its caller while it runs (the
//! `orient` program shows it as a bar or as log lines). The observer only watches: a run with
//! an observer gives bit-identical results to a run without one.

/// One report of a task in progress: `done` of `total`, both in `unit`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress<'a> {
    /// The task, lower case, e.g. `"forward filter"`, `"writing navresult.nav"`.
    pub task: &'a str,
    /// The work done so far, `0 ≤ done ≤ total`.
    pub done: f64,
    /// All the work of the task (> 0), in the same unit as `done`.
    pub total: f64,
    /// The unit of `done` and `total`: `"s"` (seconds of data, from the first epoch),
    /// `"epochs"`, `"files"` (read or written), `"stages"`.
    pub unit: &'static str,
}

impl Progress<'_> {
    /// `done / total` clamped to [0, 1]: the share of the task's work that is done, in its unit
    /// (not a share of the wall-clock time); 1 when the task is finished.
    pub fn fraction(&self) -> f64 {
        if self.total > 0.0 {
            (self.done / self.total).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }
}

/// The observer of [`Progress`] reports, called on the working thread. The reports of one
/// task come in order with `done` not decreasing, the last one with `done == total`; tasks
/// follow each other (never interleaved).
pub type ProgressFn<'a> = dyn FnMut(Progress<'_>) + 'a;

/// An observer that ignores every report (the functions without an observer use it).
pub fn ignore_progress(_: Progress<'_>) {}

/// A counter of the `total` steps of `task` (files, stages) for an observer: each
/// [`StepCounter::step`] reports the next count, 0 at the first call (the task starts) and
/// `total` at the last (it ends).
pub struct StepCounter<'p, 'a> {
    task: &'static str,
    unit: &'static str,
    done: usize,
    total: usize,
    progress: &'p mut ProgressFn<'a>,
}

impl<'p, 'a> StepCounter<'p, 'a> {
    /// A counter of `total` steps in `unit` of `task`, reporting to `progress`.
    pub fn new(
        task: &'static str,
        total: usize,
        unit: &'static str,
        progress: &'p mut ProgressFn<'a>,
    ) -> Self {
        Self {
            task,
            unit,
            done: 0,
            total,
            progress,
        }
    }

    /// Reports the current count and counts one more step.
    pub fn step(&mut self) {
        (self.progress)(Progress {
            task: self.task,
            done: self.done.min(self.total) as f64,
            total: self.total as f64,
            unit: self.unit,
        });
        self.done += 1;
    }
}
