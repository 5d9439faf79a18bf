//! The conventions a user must know are in `docs/conventions.md`, and the `--help` of every
//! option that takes a convention says so: each such option names the file, and every section
//! (`§Name`) a help text cites is a `## Name` heading of the file.

use std::path::Path;
use std::process::Command;

/// The convention-taking options of each command.
const OPTIONS: &[(&str, &[&str])] = &[
    (
        "adjust",
        &[
            "--sbet",
            "--exposures",
            "--smrmsg",
            "--smrmsg-max-gap",
            "--eop",
            "--angles",
            "--origin",
            "--mounting",
            "--ins-sigma",
            "--offset",
            "--offset-prior-sigma",
            "--time-offset",
            "--boresight-prior-sigma",
            "--control",
            "--control-crs",
        ],
    ),
    (
        "georef",
        &[
            "--sbet",
            "--exposures",
            "--smrmsg",
            "--smrmsg-max-gap",
            "--eop",
            "--angles",
            "--origin",
            "--mounting",
            "--ins-sigma",
            "--calibration",
            "--height",
            "--dem",
        ],
    ),
    (
        "calibrate",
        &["--pixel-mm", "--focal-mm", "--affinity", "--opencv-yaml"],
    ),
    ("ins", &["--config", "--imu", "--gnss", "--out", "--week"]),
];

const DOC: &str = "docs/conventions.md";

fn help(command: Option<&str>) -> String {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_orient"));
    if let Some(c) = command {
        cmd.arg(c);
    }
    let out = cmd.arg("--help").output().expect("run orient");
    assert!(out.status.success(), "orient {command:?} --help failed");
    String::from_utf8(out.stdout).expect("UTF-8 help")
}

/// The help block of `option` in `help`: its line and the lines up to the next option.
fn option_block<'a>(help: &'a str, option: &str) -> Option<Vec<&'a str>> {
    let lines: Vec<&str> = help.lines().collect();
    let is_option_line = |line: &str, name: &str| {
        line.trim_start()
            .split([' ', ',', '='])
            .any(|token| token == name)
            && line.trim_start().starts_with('-')
    };
    let start = lines.iter().position(|l| is_option_line(l, option))?;
    let end = lines[start + 1..]
        .iter()
        .position(|l| l.trim_start().starts_with('-'))
        .map_or(lines.len(), |k| start + 1 + k);
    Some(lines[start..end].to_vec())
}

/// The section names cited as `§Name` in `text`.
fn anchors(text: &str) -> Vec<String> {
    text.split('§')
        .skip(1)
        .map(|rest| {
            rest.chars()
                .take_while(|c| c.is_alphanumeric() || *c == '-')
                .collect::<String>()
        })
        .collect()
}

#[test]
fn convention_options_name_the_conventions_document_and_its_sections_exist() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join(DOC)).expect("docs/conventions.md");
    let headings: Vec<&str> = doc
        .lines()
        .filter_map(|l| l.strip_prefix("## "))
        .map(str::trim)
        .collect();
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md");
    assert!(readme.contains(DOC), "README.md does not link {DOC}");

    let top = help(None);
    assert!(
        top.contains(DOC),
        "`orient --help` does not name {DOC}:\n{top}"
    );
    let mut cited = anchors(&top);
    for (command, options) in OPTIONS {
        let text = help(Some(command));
        for option in *options {
            let block = option_block(&text, option)
                .unwrap_or_else(|| panic!("`orient {command} --help` has no {option}:\n{text}"))
                .join(" ");
            assert!(
                block.contains(DOC),
                "`orient {command} --help`: {option} does not name {DOC}: {block}"
            );
            assert!(
                !anchors(&block).is_empty(),
                "`orient {command} --help`: {option} names no section (§Name): {block}"
            );
        }
        cited.extend(anchors(&text));
    }
    assert!(cited.len() >= 20, "too few sections cited: {cited:?}");
    for anchor in &cited {
        assert!(
            headings.contains(&anchor.as_str()),
            "a help text cites {DOC} §{anchor}, which is no `## {anchor}` heading of it \
             (headings: {headings:?})"
        );
    }
}

/// Every command of `orient --help` has its own one-line description (a doc comment that
/// lands on the wrong variant leaves one empty and gives another two).
#[test]
fn every_command_is_described() {
    let out = Command::new(env!("CARGO_BIN_EXE_orient"))
        .arg("--help")
        .output()
        .expect("run orient --help");
    let help = String::from_utf8_lossy(&out.stdout);
    let commands = help
        .split("Commands:\n")
        .nth(1)
        .and_then(|rest| rest.split("\n\n").next())
        .expect("a Commands: section");
    for line in commands.lines() {
        let mut words = line.split_whitespace();
        let name = words.next().expect("a command name");
        let description: Vec<&str> = words.collect();
        assert!(
            !description.is_empty(),
            "`orient {name}` has no description"
        );
    }
    let schema = commands
        .lines()
        .find(|l| l.trim_start().starts_with("schema "))
        .expect("orient schema");
    assert!(schema.contains("Print the schema"), "{schema}");
}
