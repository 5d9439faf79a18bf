//! What a solve's termination means for the command: exit codes and whether files are
//! written (docs/exit-codes.md).
//!
//! | exit | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | an error: bad input, a file that cannot be read or written, a step that cannot run |
//! | 2 | the command line is wrong (clap) |
//! | 3 | NO_CONVERGENCE: the iteration limit stopped the adjustment |
//! | 4 | FAILURE: no usable result (every step failed, a non-finite cost, false convergence) |
//!
//! On 3 and 4 the report (or JSON) is still printed, with the reason; result files are written
//! only with `--write-anyway`, and the exit code stays 3 or 4.

use std::process::ExitCode;

use orient_ba::{Outcome, TerminationReason};

/// An adjustment that ran but gave no solution (exit 3 or 4).
#[derive(Debug)]
pub struct Unusable {
    pub outcome: Outcome,
    pub termination: String,
    /// Whether the result files were written anyway (`--write-anyway`).
    pub written: bool,
}

impl std::fmt::Display for Unusable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the adjustment ended in {}", self.termination)?;
        if self.written {
            write!(
                f,
                "; the result files were written because of --write-anyway"
            )
        } else {
            write!(f, "; no result file written (--write-anyway writes them)")
        }
    }
}

impl std::error::Error for Unusable {}

/// `None` when the termination is a convergence; otherwise what to report.
pub fn unusable(termination: &TerminationReason, write_anyway: bool) -> Option<Unusable> {
    match termination.outcome() {
        Outcome::Converged => None,
        outcome => Some(Unusable {
            outcome,
            termination: termination.to_string(),
            written: write_anyway,
        }),
    }
}

/// The exit code of a command that failed with `error`.
pub fn exit_code(error: &anyhow::Error) -> ExitCode {
    match error.downcast_ref::<Unusable>().map(|u| u.outcome) {
        Some(Outcome::NoConvergence) => ExitCode::from(3),
        Some(Outcome::Failure) => ExitCode::from(4),
        _ => ExitCode::FAILURE,
    }
}

/// Prints the result (`value` with `--json`, else `text`) and returns the command's outcome:
/// `Err(unusable)` for exit 3 or 4, else `Ok`. The last step of `adjust` and `calibrate`.
pub fn print_and_finish(
    json: bool,
    value: &serde_json::Value,
    text: &str,
    unusable: Option<Unusable>,
) -> anyhow::Result<()> {
    if json {
        println!("{value}");
    } else {
        print!("{text}");
    }
    match unusable {
        Some(u) => Err(u.into()),
        None => Ok(()),
    }
}
