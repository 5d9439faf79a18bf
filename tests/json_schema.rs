//! `orient schema` prints docs/json-schema.md, which has a section for every command with
//! `--json` and lists `schema_version` in each (the end-to-end tests of each command check
//! their emitted keys against it: `common::undocumented_keys`).

mod common;

#[test]
fn schema_prints_the_documented_schema() {
    let printed = common::ok(&common::orient(&["schema"]));
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/json-schema.md"),
    )
    .unwrap();
    assert_eq!(printed, doc);
    for command in ["adjust", "georef", "ins", "calibrate", "demo", "bal"] {
        let heading = format!("## `orient {command} --json`");
        let section = doc
            .split("\n## ")
            .find(|s| format!("## {s}").starts_with(&heading))
            .unwrap_or_else(|| panic!("no section {heading}"));
        assert!(
            section.contains("| `schema_version` |")
                || section.contains("Includes the keys of `orient adjust --json`"),
            "{command}"
        );
    }
}

#[test]
fn an_undocumented_key_is_found() {
    let v = serde_json::json!({"schema_version": 1, "sigma0": 1.0, "no_such_key_m": [{"x": 1}]});
    assert_eq!(
        common::undocumented_keys(&v, "adjust"),
        vec!["no_such_key_m".to_string(), "no_such_key_m[].x".to_string()]
    );
}
