//! Progress and messages on stderr (issue 13 item 4): `orient simulate` and `orient ins` on a
//! 1-hour 200 Hz data set show progress lines with increasing percentages when stderr is not a
//! terminal; `-q` leaves stderr empty and stdout unchanged; `--json` with progress on gives
//! exactly one JSON document on stdout; `-v` adds the debug lines; `adjust --json --out`
//! parses while its messages go to stderr (they stay with `ORIENT_PROGRESS=off`, not with `-q`).

mod common;

use std::path::Path;
use std::process::{Command, Output};

/// `orient ARGS` with `ORIENT_PROGRESS` as given (`None`: unset, the default mode).
fn orient_env<S: AsRef<std::ffi::OsStr>>(args: &[S], progress: Option<&str>) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_orient"));
    cmd.args(args).env_remove("ORIENT_PROGRESS");
    if let Some(p) = progress {
        cmd.env("ORIENT_PROGRESS", p);
    }
    cmd.output().expect("run orient")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The percentages of the lines `COMMAND: TASK P % (…)` of one task, in order.
fn percentages(stderr: &str, prefix: &str) -> Vec<f64> {
    stderr
        .lines()
        .filter_map(|l| l.strip_prefix(prefix)?.trim_start().split(" % (").next())
        .map(|p| p.trim().parse::<f64>().expect("a percentage"))
        .collect()
}

/// At least `min` lines, strictly increasing, the last 100 %.
fn assert_increasing_to_100(stderr: &str, prefix: &str, min: usize) {
    let p = percentages(stderr, prefix);
    assert!(p.len() >= min, "{prefix}: {p:?} in\n{stderr}");
    assert!(p.windows(2).all(|w| w[1] > w[0]), "{prefix}: {p:?}");
    assert_eq!(p.last(), Some(&100.0), "{prefix}: {p:?}");
}

/// The `--json` document of `orient ins` without its wall-clock times.
fn without_timings(stdout: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(stdout).expect("one JSON document");
    v.as_object_mut().expect("an object").remove("seconds");
    v
}

#[test]
fn one_hour_ins_shows_progress_quiet_is_silent_json_parses() {
    let dir = common::scratch_dir("progress-ins-1h");
    let data = dir.join("data");
    let sim = orient_env(
        &[
            "simulate",
            "--minutes",
            "60",
            "--out",
            data.to_str().unwrap(),
        ],
        None,
    );
    let sim_err = stderr(&sim);
    assert!(sim.status.success(), "{sim_err}");
    assert_increasing_to_100(&sim_err, "simulate: simulating", 4);
    assert_increasing_to_100(&sim_err, "simulate: writing", 4);
    let config = data.join("config.yaml");
    let config = config.to_str().unwrap();
    let out = |name: &str| dir.join(name).to_str().unwrap().to_string();

    // The default (stderr is a pipe here): lines; every epoch written, smoothed.
    let (o1, o2, o3, o4) = (out("o1"), out("o2"), out("o3"), out("o4"));
    let run = orient_env(&["ins", "--config", config, "--out", &o1, "--smooth"], None);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    println!("{err}");
    assert_increasing_to_100(&err, "ins: reading", 3);
    assert_increasing_to_100(&err, "ins: forward filter", 10);
    assert_increasing_to_100(&err, "ins: smoother", 5);
    assert_increasing_to_100(&err, "ins: writing", 3);
    assert!(err.contains("(3660 of 3660 s)"), "{err}");
    assert!(
        String::from_utf8_lossy(&run.stdout).contains("732000 epochs written"),
        "the report on stdout"
    );

    // --json with progress on: stdout is one JSON document, stderr has the progress.
    let args = |o: &str, extra: &[&'static str]| {
        let mut a = vec![
            "ins".to_string(),
            "--config".into(),
            config.into(),
            "--out".into(),
            o.into(),
            "--output-interval".into(),
            "1".into(),
            "--json".into(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let a = args(&o2, &[]);
    let json = orient_env(&a, None);
    assert!(json.status.success(), "{}", stderr(&json));
    let doc = without_timings(&json.stdout);
    assert_eq!(doc["epochs_written"], 3661);
    assert_increasing_to_100(&stderr(&json), "ins: forward filter", 10);

    // -q: nothing on stderr, the same document on stdout.
    let a = args(&o3, &["-q"]);
    let quiet = orient_env(&a, None);
    assert!(quiet.status.success());
    assert_eq!(stderr(&quiet), "", "-q must be silent");
    let mut quiet_doc = without_timings(&quiet.stdout);
    // The output folder is the only input that differs.
    quiet_doc["files"] = doc["files"].clone();
    assert_eq!(quiet_doc, doc, "-q changed the results");

    // ORIENT_PROGRESS=off: no progress lines; -v: each task's time as a debug line.
    let a = args(&o4, &[]);
    let off = orient_env(&a, Some("off"));
    assert!(off.status.success());
    assert_eq!(stderr(&off), "", "ORIENT_PROGRESS=off");
    let a = args(&o4, &["-v"]);
    let verbose = orient_env(&a, Some("off"));
    let verr = stderr(&verbose);
    assert!(verbose.status.success(), "{verr}");
    assert!(verr.contains("debug: ins: forward filter took"), "{verr}");

    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn adjust_json_parses_with_messages_on_stderr() {
    let Some(xml) = common::shared_data("dbat/script/camcaldemo/camcaldemo.xml") else {
        return;
    };
    let dir = common::scratch_dir("progress-adjust-json");
    let out_dir = dir.join("out");
    let run = orient_env(
        &[
            "adjust",
            xml.to_str().unwrap(),
            "--json",
            "--out",
            out_dir.to_str().unwrap(),
        ],
        Some("off"),
    );
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    let doc: serde_json::Value = serde_json::from_slice(&run.stdout).expect("one JSON document");
    assert!(doc.get("schema_version").is_some(), "{doc}");
    let wrote = Path::new(&out_dir).join("adjustment.json");
    assert!(
        err.lines()
            .any(|l| l == format!("wrote {}", wrote.display())),
        "the files written are named on stderr, with progress off too: {err}"
    );
    let quiet = orient_env(
        &[
            "-q",
            "adjust",
            xml.to_str().unwrap(),
            "--json",
            "--out",
            dir.join("out-q").to_str().unwrap(),
        ],
        Some("lines"),
    );
    assert!(quiet.status.success());
    assert_eq!(stderr(&quiet), "", "-q must be silent");
    let _ = std::fs::remove_dir_all(&dir);
}
