//! Shared helpers of the end-to-end tests.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// `../shared/data/<relative>` (or `$ORIENT_SHARED_DATA/<relative>`), or `None` after printing
/// that the test is skipped. With `ORIENT_REQUIRE_SHARED_DATA=1` (set by `.ci/run`) a missing
/// file is a failure instead.
pub fn shared_data(relative: &str) -> Option<PathBuf> {
    let root = std::env::var_os("ORIENT_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let path = root.join(relative);
    if path.is_file() {
        return Some(path);
    }
    if std::env::var("ORIENT_REQUIRE_SHARED_DATA").as_deref() == Ok("1") {
        panic!(
            "{} not found and ORIENT_REQUIRE_SHARED_DATA=1: the shared data folder is required",
            path.display()
        );
    }
    eprintln!("skipped: {} not found", path.display());
    None
}

/// A fresh scratch directory for one test.
pub fn scratch_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("orient-test-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temporary directory");
    dir
}

/// Solver options for reproducing reference results: converged far below their printed
/// digits (function and parameter tolerance 1e-12, at most 100 iterations).
pub fn tight_options() -> orient_ba::Options {
    orient_ba::Options {
        max_num_iterations: 100,
        function_tolerance: 1e-12,
        parameter_tolerance: 1e-12,
        ..orient_ba::Options::default()
    }
}

/// Runs the `orient` binary of this build with `args`.
pub fn orient<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_orient"))
        .args(args)
        .output()
        .expect("run orient")
}

/// `orient simulate --plan aims --seed SEED --out DIR`, which must succeed: the AIMS mission as
/// the files a user has (project, exposures, EOP file, INS data set, truth); its standard output.
pub fn simulate_aims(dir: &std::path::Path, seed: &str) -> String {
    let out = dir.to_str().expect("UTF-8 path");
    ok(&orient(&[
        "simulate", "--plan", "aims", "--seed", seed, "--out", out,
    ]))
}

/// The standard output of a run that must have succeeded (its standard error otherwise).
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The keys of a `--json` document that its section of `docs/json-schema.md` does not list:
/// every object key as a path (`cameras[].sigma.c_mm`, `[]` for array elements), checked against
/// the backticked first column of the table under the heading that starts with
/// ``## `orient COMMAND --json` ``.
pub fn undocumented_keys(value: &serde_json::Value, command: &str) -> Vec<String> {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/json-schema.md"),
    )
    .expect("docs/json-schema.md");
    let section = |command: &str| -> String {
        let heading = format!("## `orient {command} --json`");
        doc.split("\n## ")
            .find(|s| format!("## {s}").starts_with(&heading))
            .unwrap_or_else(|| panic!("no section {heading}"))
            .to_string()
    };
    let own = section(command);
    // "Includes the keys of `orient OTHER --json`" adds that section's keys.
    let included = own
        .lines()
        .find_map(|l| l.strip_prefix("Includes the keys of `orient "))
        .and_then(|rest| rest.split(" --json`").next())
        .map(section);
    let documented: std::collections::BTreeSet<&str> = std::iter::once(&own)
        .chain(included.as_ref())
        .flat_map(|s| s.lines())
        .filter_map(|l| l.strip_prefix("| `")?.split('`').next())
        .collect();
    let mut keys = std::collections::BTreeSet::new();
    key_paths(value, "", &mut keys);
    keys.into_iter()
        .filter(|k| !documented.contains(k.as_str()))
        .collect()
}

fn key_paths(v: &serde_json::Value, prefix: &str, out: &mut std::collections::BTreeSet<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                key_paths(x, &p, out);
                out.insert(p);
            }
        }
        serde_json::Value::Array(a) => {
            for x in a {
                key_paths(x, &format!("{prefix}[]"), out);
            }
        }
        _ => {}
    }
}
