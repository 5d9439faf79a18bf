//! Reading whole projects: small inline ones written to a temporary folder, and the
//! shipped camcal and sxb projects of `../shared/data`.

use std::path::PathBuf;

use super::cameras::read_camera_document;
use super::*;
use crate::test_support::{shared_file, temp_files};
use crate::IoError;

// ---- small inline projects ----

const CAMERA: &str = "<cameras><camera><id>1</id><unit>mm</unit>\
    <sensor>auto,4.8</sensor><image>640,480</image><focal>5</focal></camera></cameras>";

const CTRL: &str = "# id,label,x,y,z\n1001,CP1,0,1,0\n1002,CP2,1,1,0\n1003,CP3,0,0,0\n";
const IMAGES: &str = "# id, path\n1, img/a.jpg\n2, img/b.jpg\n";
const PTS: &str = "# im,id,x,y,sxy\n1, 1001, 10.5, 20.25, 0.1\n1, 1002, 11, 21, 0.1\n\
                   2, 1001, 12, 22, 0.1\n2, 7, 13, 23, 0.1\n";

fn script(ctrl: &str, image_pts: &str, ops: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<document dbat_script_version="1.0">
  <c>comment <!-- an XML comment inside --> <anything/></c>
  <meta><name>t</name><project_unit>m</project_unit></meta>
  <input base_dir="$HERE">
{ctrl}
<images image_base_dir="$DBAT"><file format="id,path">images.txt</file></images>
{image_pts}
{CAMERA}
  </input>
  <operations>{ops}</operations>
</document>
"#
    )
}

const CTRL_ELEMENT: &str = r#"<ctrl_pts><file format="id,label,x,y,z">ctrl.txt</file></ctrl_pts>"#;
const PTS_ELEMENT: &str = r#"<image_pts><file format="im,id,x,y,sxy">pts.txt</file></image_pts>"#;

/// Writes a project with `xml` and the default tables, `overrides` replacing or adding
/// files, and reads it.
fn read_project(name: &str, xml: &str, overrides: &[(&str, &str)]) -> Result<DbatScript, IoError> {
    let mut files: Vec<(&str, &str)> = vec![
        ("project.xml", xml),
        ("ctrl.txt", CTRL),
        ("images.txt", IMAGES),
        ("pts.txt", PTS),
    ];
    for (f, content) in overrides {
        files.retain(|(g, _)| g != f);
        files.push((f, content));
    }
    let dir = temp_files(name, &files);
    let result = read_dbat_script(&dir.join("project.xml"));
    std::fs::remove_dir_all(&dir).unwrap();
    result
}

fn line_of(text: &str, needle: &str) -> usize {
    1 + text
        .lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("`{needle}` not in the text"))
}

fn assert_parse(e: &IoError, file_ends: &str, line: usize, field: &str, message_has: &str) {
    match e {
        IoError::Parse {
            file,
            line: l,
            field: f,
            message,
        } => {
            assert!(file.ends_with(file_ends), "{e}");
            assert_eq!((*l, f.as_str()), (line, field), "{e}");
            assert!(message.contains(message_has), "{e}");
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn reads_a_small_project() {
    let ops = r#"<operation min_rays="3">check_ray_count</operation>
        <operation><set_initial_values><io>loaded</io><op><all>loaded</all></op></set_initial_values></operation>
        <operation>bundle_adjustment</operation>
        <operation>plot_everything</operation>
        <operation><datum type="gauge"><c>x</c><point>1001</point></datum></operation>"#;
    let s = read_project("small", &script(CTRL_ELEMENT, PTS_ELEMENT, ops), &[]).unwrap();
    assert_eq!(s.script_version.as_deref(), Some("1.0"));
    assert_eq!(s.meta.name.as_deref(), Some("t"));
    assert_eq!(s.meta.project_unit.as_deref(), Some("m"));
    assert_eq!(s.control_points.len(), 3);
    assert_eq!(s.control_points[2].id, 1003);
    assert_eq!(s.control_points[2].label.as_deref(), Some("CP3"));
    assert_eq!(s.control_points[1].pos, [1.0, 1.0, 0.0]);
    assert_eq!(s.control_points[1].sigma, [None; 3]);
    assert_eq!(
        (s.control_points[1].source, s.control_points[1].line),
        (0, 3)
    );
    assert!(s.check_points.is_empty());
    assert_eq!(s.images.len(), 2);
    assert_eq!(s.images[1].label, "b.jpg");
    assert_eq!(s.images[1].resolved_path, "$DBAT/img/b.jpg");
    assert_eq!(s.image_base_dir.raw.as_deref(), Some("$DBAT"));
    assert_eq!(s.image_points.len(), 4);
    let p = &s.image_points[0];
    assert_eq!(
        (p.image_id, p.point_id, p.x_px, p.y_px, p.sigma_px),
        (1, 1001, 10.5, 20.25, [Some(0.1); 2])
    );
    // Point 7 is a tie point: not an error.
    assert_eq!(s.image_points[3].point_id, 7);
    s.validate().unwrap();
    assert_eq!(s.cameras.len(), 1);
    let cam = &s.cameras[0];
    assert_eq!(
        cam.sensor,
        Some(SensorSize {
            width: AutoOr::Auto,
            height: 4.8
        })
    );
    assert_eq!(cam.image_size_px, Some([640, 480]));
    assert_eq!(s.sources.len(), 3);
    assert_eq!(
        s.sources.iter().map(|x| x.role).collect::<Vec<_>>(),
        [
            SourceRole::ControlPoints,
            SourceRole::Images,
            SourceRole::ImagePoints
        ]
    );
    let kinds: Vec<&OperationKind> = s.operations.iter().map(|o| &o.kind).collect();
    assert_eq!(
        kinds[0],
        &OperationKind::CheckRayCount { min_rays: Some(3) }
    );
    assert_eq!(
        kinds[1],
        &OperationKind::SetInitialValues(ParamGroups {
            io: Some(ParamSetting::Value("loaded".into())),
            eo: None,
            op: Some(ParamSetting::Map(vec![("all".into(), "loaded".into())])),
        })
    );
    assert_eq!(kinds[2], &OperationKind::BundleAdjustment);
    assert_eq!(
        kinds[3],
        &OperationKind::Other {
            name: "plot_everything".into(),
            attributes: vec![],
            children: String::new()
        }
    );
    let OperationKind::Other {
        name,
        attributes,
        children,
    } = kinds[4]
    else {
        panic!("{:?}", kinds[4]);
    };
    assert_eq!(name, "datum");
    assert_eq!(attributes, &[("type".to_owned(), "gauge".to_owned())]);
    assert_eq!(children, "<c>x</c><point>1001</point>");
    assert_eq!(
        s.operations[0].attributes,
        [("min_rays".to_owned(), "3".to_owned())]
    );
}

#[test]
fn missing_file_names_the_xml_the_element_and_the_path() {
    let xml = script(CTRL_ELEMENT, PTS_ELEMENT, "");
    let dir = temp_files(
        "missing",
        &[
            ("project.xml", &xml),
            ("images.txt", IMAGES),
            ("pts.txt", PTS),
        ],
    );
    let e = read_dbat_script(&dir.join("project.xml")).unwrap_err();
    let IoError::MissingFile {
        file,
        line,
        element,
        path,
        ..
    } = &e
    else {
        panic!("{e:?}")
    };
    assert!(file.ends_with("project.xml"), "{e}");
    assert_eq!(*line, line_of(&xml, "ctrl.txt"));
    assert_eq!(element, "input/ctrl_pts/file");
    assert_eq!(path, &dir.join("ctrl.txt"));
    let shown = e.to_string();
    assert!(
        shown.contains("project.xml:") && shown.contains("`input/ctrl_pts/file`"),
        "{shown}"
    );
    assert!(
        shown.contains(&dir.join("ctrl.txt").display().to_string()),
        "{shown}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn malformed_number_names_file_line_and_field() {
    let pts = "# im,id,x,y,sxy\n1, 1001, 10.5, 20.25, 0.1\n1, 1002, 1o1, 21, 0.1\n";
    let e = read_project(
        "number",
        &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
        &[("pts.txt", pts)],
    )
    .unwrap_err();
    assert_parse(&e, "pts.txt", 3, "x", "expected a number, found `1o1`");
    assert!(
        e.to_string()
            .ends_with("pts.txt:3: field `x`: expected a number, found `1o1`"),
        "{e}"
    );
    // A record with the wrong number of values.
    let pts = "1, 1001, 10.5, 20.25\n";
    let e = read_project(
        "count",
        &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
        &[("pts.txt", pts)],
    )
    .unwrap_err();
    assert_parse(&e, "pts.txt", 1, "record", "expected 5 values");
}

#[test]
fn sigma_must_be_positive() {
    let pts = "1, 1001, 10.5, 20.25, 0.1\n1, 1002, 11, 21, 0\n";
    let e = read_project(
        "sxy",
        &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
        &[("pts.txt", pts)],
    )
    .unwrap_err();
    assert_parse(&e, "pts.txt", 2, "sxy", "must be > 0");
    let ctrl = "1001,CP1,0,1,0,0.001\n1002,CP2,1,1,0,-0.001\n";
    let element = r#"<ctrl_pts><file format="id,label,x,y,z,sxyz">ctrl.txt</file></ctrl_pts>"#;
    let e = read_project(
        "sxyz",
        &script(element, PTS_ELEMENT, ""),
        &[("ctrl.txt", ctrl)],
    )
    .unwrap_err();
    assert_parse(&e, "ctrl.txt", 2, "sxyz", "must be > 0");
    // In an attribute of the XML.
    let element = r#"<image_pts><file format="im,id,x,y" sxy="0">pts2.txt</file></image_pts>"#;
    let xml = script(CTRL_ELEMENT, element, "");
    let e = read_project("sxy-attr", &xml, &[("pts2.txt", "1,1001,1,2\n")]).unwrap_err();
    assert_parse(
        &e,
        "project.xml",
        line_of(&xml, "pts2.txt"),
        "input/image_pts/file/@sxy",
        "must be > 0",
    );
}

#[test]
fn attribute_sigma_replaces_the_table_sigma() {
    let element = r#"<image_pts><file format="im,id,x,y,sxy" sy="0.25">pts.txt</file>
                     <file format="id,im,x,y" sxy="1.0">more.txt</file></image_pts>"#;
    let s = read_project(
        "sigma",
        &script(CTRL_ELEMENT, element, ""),
        &[("more.txt", "1003, 2, 5, 6\n")],
    )
    .unwrap();
    assert_eq!(s.image_points[0].sigma_px, [Some(0.1), Some(0.25)]);
    let last = s.image_points.last().unwrap();
    assert_eq!(
        (last.image_id, last.point_id, last.sigma_px),
        (2, 1003, [Some(1.0); 2])
    );
    assert_eq!(last.source, 3);
    assert_eq!(
        s.sources[3].attributes,
        [("sxy".to_owned(), "1.0".to_owned())]
    );
}

#[test]
fn unknown_image_id_is_reported_by_validate() {
    let pts = "1, 1001, 10.5, 20.25, 0.1\n3, 1002, 11, 21, 0.1\n9, 1002, 11, 21, 0.1\n3, 1001, 1, 2, 0.1\n";
    let s = read_project(
        "unknown-image",
        &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
        &[("pts.txt", pts)],
    )
    .unwrap();
    let e = s.validate().unwrap_err();
    assert_parse(&e, "pts.txt", 2, "im", "unknown image id 3");
    assert!(
        e.to_string()
            .contains("3 record(s) name unknown images, ids 3, 9"),
        "{e}"
    );
}

#[test]
fn duplicate_ids_are_errors() {
    let ctrl = "1001,CP1,0,1,0\n1002,CP2,1,1,0\n1001,CP3,0,0,0\n";
    let e = read_project(
        "dup-ctrl",
        &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
        &[("ctrl.txt", ctrl)],
    )
    .unwrap_err();
    assert_parse(&e, "ctrl.txt", 3, "id", "duplicate id 1001");
    let images = "1, a.jpg\n2, b.jpg\n2, c.jpg\n";
    let e = read_project(
        "dup-images",
        &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
        &[("images.txt", images)],
    )
    .unwrap_err();
    assert_parse(&e, "images.txt", 3, "id", "duplicate id 2");
    let pts = "1, 1001, 10.5, 20.25, 0.1\n1, 1001, 11, 21, 0.1\n";
    let e = read_project(
        "dup-obs",
        &script(CTRL_ELEMENT, PTS_ELEMENT, ""),
        &[("pts.txt", pts)],
    )
    .unwrap_err();
    assert_parse(
        &e,
        "pts.txt",
        2,
        "id",
        "point 1001 is measured twice in image 1",
    );
    // A control point that is also a check point.
    let both = format!(
        "{CTRL_ELEMENT}<check_pts><file format=\"id,label,x,y,z\">check.txt</file></check_pts>"
    );
    let e = read_project(
        "ctrl-and-check",
        &script(&both, PTS_ELEMENT, ""),
        &[("check.txt", "5,C5,0,0,0\n1002,X,1,1,0\n")],
    )
    .unwrap_err();
    assert_parse(
        &e,
        "check.txt",
        2,
        "id",
        "both a check point and a control point",
    );
}

#[test]
fn malformed_xml_has_line_and_column() {
    let xml = "<?xml version=\"1.0\"?>\n<document>\n  <input>\n  </inpt>\n</document>\n";
    let e = read_project("bad-xml", xml, &[]).unwrap_err();
    let IoError::Xml { file, line, .. } = &e else {
        panic!("{e:?}")
    };
    assert!(file.ends_with("project.xml"));
    assert_eq!(*line, 4, "{e}");
    assert!(e.to_string().contains("project.xml:4:"), "{e}");
    // Not UTF-8.
    let dir = temp_files("not-utf8", &[]);
    std::fs::write(
        dir.join("p.xml"),
        b"<document>\n<meta>\xff</meta></document>",
    )
    .unwrap();
    let e = read_dbat_script(&dir.join("p.xml")).unwrap_err();
    assert!(
        matches!(
            e,
            IoError::Xml {
                line: 2,
                column: 7,
                ..
            }
        ),
        "{e:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unknown_columns_and_elements_are_errors() {
    let element =
        r#"<ctrl_pts><file format="id,label,x,y,z,weight,colour">ctrl.txt</file></ctrl_pts>"#;
    let xml = script(element, PTS_ELEMENT, "");
    let e = read_project("columns", &xml, &[]).unwrap_err();
    assert_parse(
        &e,
        "project.xml",
        line_of(&xml, "weight"),
        "input/ctrl_pts/file/@format",
        "unknown columns `weight`, `colour`",
    );
    let element = r#"<ctrl_pts><file format="id,label,x,y">ctrl.txt</file></ctrl_pts>"#;
    let e = read_project("required", &script(element, PTS_ELEMENT, ""), &[]).unwrap_err();
    assert!(
        e.to_string().contains("lacks the required column `z`"),
        "{e}"
    );
    let element = r#"<ctrl_pts><file format="id,label,x,y,z,sx,sxyz">ctrl.txt</file></ctrl_pts>"#;
    let e = read_project("overlap", &script(element, PTS_ELEMENT, ""), &[]).unwrap_err();
    assert!(e.to_string().contains("column `sxyz` sets a value"), "{e}");
    let element = format!("{CTRL_ELEMENT}<gcp_pts/>");
    let e = read_project("element", &script(&element, PTS_ELEMENT, ""), &[]).unwrap_err();
    assert!(
        e.to_string()
            .contains("unknown element `<gcp_pts>` in `<input>`"),
        "{e}"
    );
    let xml = script(CTRL_ELEMENT, "", "");
    let e = read_project("no-image-pts", &xml, &[]).unwrap_err();
    assert!(e.to_string().contains("has no `<image_pts>`"), "{e}");
}

#[test]
fn paths_with_dbat_are_kept_for_images_only() {
    let element = r#"<ctrl_pts><file format="id,label,x,y,z">$DBAT/ctrl.txt</file></ctrl_pts>"#;
    let e = read_project("dbat-var", &script(element, PTS_ELEMENT, ""), &[]).unwrap_err();
    assert!(e.to_string().contains("$DBAT"), "{e}");
    // An absolute path is not prefixed; a relative base_dir is relative to the XML.
    let dir = temp_files(
        "abs",
        &[
            ("sub/ctrl.txt", CTRL),
            ("sub/images.txt", IMAGES),
            ("sub/pts.txt", PTS),
        ],
    );
    let abs = dir.join("sub/ctrl.txt").display().to_string();
    let xml = script(
        &format!(r#"<ctrl_pts><file format="id,label,x,y,z">{abs}</file></ctrl_pts>"#),
        PTS_ELEMENT,
        "",
    )
    .replace("base_dir=\"$HERE\"", "base_dir=\"sub\"");
    std::fs::write(dir.join("project.xml"), &xml).unwrap();
    let s = read_dbat_script(&dir.join("project.xml")).unwrap();
    assert_eq!(s.sources[0].path, PathBuf::from(&abs));
    assert_eq!(s.base_dir.resolved, format!("{}/sub", dir.display()));
    assert_eq!(s.images[0].resolved_path, "$DBAT/img/a.jpg");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn filters_split_one_file_into_control_and_check_points() {
    let ctrl =
        "# id,label,x,y,z,sx,sy,sz\n1001,A,0,1,0,0.02,0.02,0.04\n1002,B,1,1,0,0.02,0.02,0.04\n\
                1003,C,0,0,0,0.02,0.02,0.04\n";
    let fmt = "id,label,x,y,z,sx,sy,sz";
    let element = format!(
        r#"<ctrl_pts><file format="{fmt}">ctrl.txt</file><filter id="1002">remove</filter></ctrl_pts>
           <check_pts><file format="{fmt}">ctrl.txt</file><filter id=" 1002, 99 ">keep</filter></check_pts>"#
    );
    let s = read_project(
        "filters",
        &script(&element, PTS_ELEMENT, ""),
        &[("ctrl.txt", ctrl)],
    )
    .unwrap();
    assert_eq!(
        s.control_points.iter().map(|p| p.id).collect::<Vec<_>>(),
        [1001, 1003]
    );
    assert_eq!(
        s.check_points.iter().map(|p| p.id).collect::<Vec<_>>(),
        [1002]
    );
    assert_eq!(
        s.check_points[0].sigma,
        [Some(0.02), Some(0.02), Some(0.04)]
    );
    assert_eq!(s.sources[1].filters[0].ids, [1002, 99]);
    assert_eq!(s.sources[1].filters[0].action, FilterAction::Keep);
    let element = r#"<ctrl_pts><file format="id,label,x,y,z">ctrl.txt</file><filter id="1">drop</filter></ctrl_pts>"#;
    let e = read_project("bad-filter", &script(element, PTS_ELEMENT, ""), &[]).unwrap_err();
    assert!(e.to_string().contains("unknown filter `drop`"), "{e}");
}

#[test]
fn prior_eo_and_camera_files() {
    let element = format!(
        r#"{CTRL_ELEMENT}<prior_eo><file format="id,x,y,z,sxyz,omega,phi,kappa,sang" units="degrees">eo.txt</file></prior_eo>"#
    );
    let eo = "1, 10, 20, 30, 0.05, 1, 2, 3, 0.1\n2, 11, 21, 31, 0.05, 4, 5, 6, 0.1\n";
    let xml = script(&element, PTS_ELEMENT, "")
        .replace(CAMERA, "<cameras><file>cam.xml</file></cameras>");
    let cam = r#"<?xml version="1.0"?><document dbat_camera_version="1.0"><cameras><camera>
        <id>4</id><cc>focal</cc><pp>default</pp><aspect>auto</aspect><K>1e-3,0,0</K>
        <calibration_info><std><cc>1e-5</cc></std></calibration_info></camera></cameras></document>"#;
    let s = read_project("prior-eo", &xml, &[("eo.txt", eo), ("cam.xml", cam)]).unwrap();
    assert_eq!(s.prior_eo_angle_unit, Some(AngleUnit::Degrees));
    assert_eq!(s.prior_eo.len(), 2);
    assert_eq!(s.prior_eo[1].position, Some([11.0, 21.0, 31.0]));
    assert_eq!(s.prior_eo[1].angles_omega_phi_kappa, Some([4.0, 5.0, 6.0]));
    assert_eq!(s.prior_eo[1].sigma_angles, [Some(0.1); 3]);
    s.validate().unwrap();
    let c = &s.cameras[0];
    assert_eq!(
        (c.id, c.cc, c.pp, c.aspect),
        (
            Some(4),
            Some(CameraConstant::Focal),
            Some(PrincipalPoint::Default),
            Some(AutoOr::Auto)
        )
    );
    assert_eq!(c.k.as_deref(), Some(&[1e-3, 0.0, 0.0][..]));
    assert_eq!(
        c.other,
        [(
            "calibration_info".to_owned(),
            "<std><cc>1e-5</cc></std>".to_owned()
        )]
    );
    assert_eq!(c.source, Some(s.sources.len() - 1));
    // Angles without a unit are rejected, as in DBAT.
    let element = format!(
        r#"{CTRL_ELEMENT}<prior_eo><file format="id,omega,phi,kappa">eo.txt</file></prior_eo>"#
    );
    let e = read_project(
        "no-unit",
        &script(&element, PTS_ELEMENT, ""),
        &[("eo.txt", "1,0,0,0\n")],
    )
    .unwrap_err();
    assert!(e.to_string().contains("no angle unit"), "{e}");
    // A prior for an unknown image is reported by validate.
    let element =
        format!(r#"{CTRL_ELEMENT}<prior_eo><file format="id,x,y,z">eo.txt</file></prior_eo>"#);
    let s = read_project(
        "eo-unknown",
        &script(&element, PTS_ELEMENT, ""),
        &[("eo.txt", "1,0,0,0\n5,0,0,0\n")],
    )
    .unwrap();
    assert_parse(
        &s.validate().unwrap_err(),
        "eo.txt",
        2,
        "id",
        "unknown image id 5",
    );
}

#[test]
fn camera_values_are_checked() {
    let xml =
        script(CTRL_ELEMENT, PTS_ELEMENT, "").replace("<focal>5</focal>", "<focal>five</focal>");
    let e = read_project("bad-focal", &xml, &[]).unwrap_err();
    assert_parse(
        &e,
        "project.xml",
        line_of(&xml, "five"),
        "input/cameras/camera/focal",
        "expected a number",
    );
    let xml = script(CTRL_ELEMENT, PTS_ELEMENT, "").replace("auto,4.8", "4.8");
    let e = read_project("bad-sensor", &xml, &[]).unwrap_err();
    assert!(
        e.to_string()
            .contains("field `input/cameras/camera/sensor`"),
        "{e}"
    );
}

// ---- the shipped scripts (DESIGN.md §5) ----

#[test]
fn reads_camcaldemo() {
    let Some(path) = shared_file("dbat/script/camcaldemo/camcaldemo.xml") else {
        return;
    };
    let s = read_dbat_script(&path).unwrap();
    s.validate().unwrap();
    assert_eq!(s.script_version.as_deref(), Some("1.0.0"));
    assert_eq!(s.meta.name.as_deref(), Some("Camcaldemo"));
    assert_eq!(s.meta.project_unit.as_deref(), Some("m"));
    assert_eq!(s.base_dir.raw.as_deref(), Some("$HERE"));
    assert_eq!(PathBuf::from(&s.base_dir.resolved), path.parent().unwrap());

    assert_eq!(s.control_points.len(), 4);
    let ids: Vec<u64> = s.control_points.iter().map(|p| p.id).collect();
    assert_eq!(ids, [1001, 1002, 1003, 1004]);
    assert_eq!(s.control_points[0].label.as_deref(), Some("CP1"));
    assert_eq!(s.control_points[0].pos, [0.0, 1.0, 0.0]);
    assert_eq!(s.control_points[3].pos, [1.0, 0.0, 0.0]);
    assert!(s.control_points.iter().all(|p| p.sigma == [None; 3]));
    assert!(s.check_points.is_empty());
    assert!(s.prior_eo.is_empty());

    assert_eq!(s.images.len(), 21);
    assert_eq!(s.images[0].id, 1);
    assert_eq!(s.images[0].path, "data/dbat/images/cam/P8250021.JPG");
    assert_eq!(s.images[0].label, "P8250021.JPG");
    assert_eq!(
        s.images[20].resolved_path,
        "$DBAT/data/dbat/images/cam/P8250041.JPG"
    );

    assert_eq!(s.image_points.len(), 2074);
    let first = &s.image_points[0];
    assert_eq!(
        (
            first.image_id,
            first.point_id,
            first.x_px,
            first.y_px,
            first.sigma_px
        ),
        (1, 2, 1429.1871, 1456.4278, [Some(0.1); 2])
    );
    let last = s.image_points.last().unwrap();
    assert_eq!(
        (last.image_id, last.point_id, last.x_px, last.y_px),
        (21, 90, 1516.1312, 57.9018)
    );
    assert!(s.image_points.iter().all(|p| p.sigma_px == [Some(0.1); 2]));
    let mut point_ids: Vec<u64> = s.image_points.iter().map(|p| p.point_id).collect();
    point_ids.sort_unstable();
    point_ids.dedup();
    assert_eq!(point_ids.len(), 100);

    assert_eq!(s.cameras.len(), 1);
    let c = &s.cameras[0];
    assert_eq!(c.id, Some(1));
    assert_eq!(c.name.as_deref(), Some("Olympus Camedia C4040Z"));
    assert_eq!(c.unit.as_deref(), Some("mm"));
    assert_eq!(
        c.sensor,
        Some(SensorSize {
            width: AutoOr::Auto,
            height: 5.43764
        })
    );
    assert_eq!(c.image_size_px, Some([2272, 1704]));
    assert_eq!(c.aspect, Some(AutoOr::Value(1.0)));
    assert_eq!(c.focal, Some(7.5));
    assert_eq!((c.model, c.n_k, c.n_p), (Some(3), Some(3), Some(2)));
    assert_eq!((c.cc, c.pp, c.k.as_ref(), c.skew), (None, None, None, None));

    let kinds: Vec<&OperationKind> = s.operations.iter().map(|o| &o.kind).collect();
    let map = |pairs: &[(&str, &str)]| {
        Some(ParamSetting::Map(
            pairs
                .iter()
                .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
                .collect(),
        ))
    };
    assert_eq!(
        kinds,
        [
            &OperationKind::CheckRayCount { min_rays: Some(2) },
            &OperationKind::SetInitialValues(ParamGroups {
                io: map(&[("all", "default")]),
                eo: None,
                op: map(&[("all", "loaded")]),
            }),
            &OperationKind::SetBundleEstimateParams(ParamGroups {
                io: map(&[("all", "true"), ("skew", "false")]),
                eo: map(&[("all", "true")]),
                op: map(&[("all", "default")]),
            }),
            &OperationKind::SpatialResection,
            &OperationKind::ForwardIntersection,
            &OperationKind::BundleAdjustment,
        ]
    );
}

#[test]
fn reads_sxb_with_its_check_points() {
    let Some(path) = shared_file("dbat/script/sxb/sxb.xml") else {
        return;
    };
    let s = read_dbat_script(&path).unwrap();
    s.validate().unwrap();
    assert_eq!(s.script_version.as_deref(), Some("1.0"));
    assert_eq!(s.images.len(), 5);
    assert_eq!(s.images[4].label, "9111.jpg");

    // 16 points in reference/sxb-control.txt; 351 and 410 are check points.
    assert_eq!(s.control_points.len(), 14);
    assert_eq!(s.check_points.len(), 2);
    let check: Vec<(u64, Option<&str>)> = s
        .check_points
        .iter()
        .map(|p| (p.id, p.label.as_deref()))
        .collect();
    assert_eq!(check, [(410, Some("B3.11")), (351, Some("B4.6"))]);
    assert!(!s.control_points.iter().any(|p| p.id == 351 || p.id == 410));
    let all = read_object_points(&s.sources[0].path, "id,label,x,y,z,sx,sy,sz").unwrap();
    assert_eq!(all.len(), 16);
    assert_eq!(s.sources[0].path, s.sources[1].path);
    assert_eq!(s.sources[0].filters[0].action, FilterAction::Remove);
    assert_eq!(s.sources[1].filters[0].action, FilterAction::Keep);
    assert_eq!(s.sources[1].filters[0].ids, [351, 410]);
    let p317 = &s.control_points[0];
    assert_eq!(p317.id, 317);
    assert_eq!(p317.pos, [999604.580, 112344.443, 139.453]);
    assert_eq!(p317.sigma, [Some(0.02), Some(0.02), Some(0.04)]);

    // 47 marked points with σ 0.5 px and 1149 smart points with σ 1.0 px (XML attributes).
    assert_eq!(s.image_points.len(), 47 + 1149);
    let (marked, smart) = s.image_points.split_at(47);
    assert!(marked.iter().all(|p| p.sigma_px == [Some(0.5); 2]));
    assert!(smart.iter().all(|p| p.sigma_px == [Some(1.0); 2]));
    assert_eq!(
        (
            marked[0].point_id,
            marked[0].image_id,
            marked[0].x_px,
            marked[0].y_px
        ),
        (317, 1, 5007.6667, 7275.6667)
    );
    let last = smart.last().unwrap();
    assert_eq!(
        (last.point_id, last.image_id, last.x_px, last.y_px),
        (67475, 5, 4236.3790, 10617.6950)
    );
    // Every control and check point is measured.
    for p in s.control_points.iter().chain(&s.check_points) {
        assert!(marked.iter().any(|m| m.point_id == p.id), "{}", p.id);
    }

    let c = &s.cameras[0];
    assert_eq!(c.id, None);
    assert_eq!(c.name.as_deref(), Some("Aerial camera"));
    assert_eq!(
        c.sensor,
        Some(SensorSize {
            width: AutoOr::Value(53.148),
            height: 77.976
        })
    );
    assert_eq!(c.image_size_px, Some([8858, 12996]));
    assert_eq!(
        (c.focal, c.cc),
        (Some(123.0), Some(CameraConstant::Value(123.9392)))
    );
    assert_eq!(c.pp, Some(PrincipalPoint::Value([26.577, 38.811])));
    assert_eq!(c.k.as_deref(), Some(&[0.0; 3][..]));
    assert_eq!(c.p.as_deref(), Some(&[0.0; 2][..]));
    assert_eq!(
        (c.model, c.skew, c.aspect),
        (Some(3), Some(0.0), Some(AutoOr::Value(1.0)))
    );
    assert_eq!((c.n_k, c.n_p), (None, None));

    assert_eq!(s.operations.len(), 6);
    assert_eq!(
        s.operations[1].kind,
        OperationKind::SetInitialValues(ParamGroups {
            io: Some(ParamSetting::Value("loaded".into())),
            eo: None,
            op: Some(ParamSetting::Value("loaded".into())),
        })
    );
    let OperationKind::SetBundleEstimateParams(groups) = &s.operations[2].kind else {
        panic!("{:?}", s.operations[2]);
    };
    assert_eq!(groups.io, Some(ParamSetting::Value("false".into())));
    assert_eq!(groups.eo.as_ref().and_then(|g| g.get("all")), Some("true"));
    assert_eq!(
        groups.op.as_ref().and_then(|g| g.get("all")),
        Some("default")
    );
}

#[test]
fn reads_the_camera_documents_and_the_fake_camera_positions() {
    // DBAT's full-precision camcal result.
    // The values as written (17+ digits), parsed as the reader parses them.
    let f = |text: &str| text.parse::<f64>().unwrap();
    if let Some(path) = shared_file("dbat/script/camcaldemo/result/c4040z.xml") {
        let text = std::fs::read_to_string(&path).unwrap();
        let cams = read_camera_document(&text, &path, 0).unwrap();
        assert_eq!(cams.len(), 1);
        let c = &cams[0];
        assert_eq!(c.name.as_deref(), Some("Olympus Camedia C4040Z"));
        assert_eq!(c.calibrated, Some(true));
        assert_eq!(c.image_size_px, Some([2272, 1704]));
        assert_eq!(
            c.sensor,
            Some(SensorSize {
                width: AutoOr::Value(f("7.25301132255482273")),
                height: f("5.43764000000000003")
            })
        );
        assert_eq!(c.aspect, Some(AutoOr::Value(f("0.999610402322309577"))));
        assert_eq!(c.cc, Some(CameraConstant::Value(f("7.45699532273933752"))));
        assert_eq!(
            c.pp,
            Some(PrincipalPoint::Value([
                f("3.61546239970888994"),
                f("2.61329279848268081")
            ]))
        );
        assert_eq!(
            c.k.as_deref(),
            Some(
                &[
                    f("0.00458860662755811253"),
                    f("-4.51350997187018702e-05"),
                    f("-2.05253370760761127e-06")
                ][..]
            )
        );
        assert_eq!(c.p.as_ref().map(Vec::len), Some(2));
    }
    // The camera file beside camcaldemo.xml (not named by it) is a template whose `<cc>` is
    // `0,0`: two values where DBAT reads one (its `sscanf` silently takes the first); this
    // reader rejects it.
    if let Some(path) = shared_file("dbat/script/camcaldemo/c4040z.xml") {
        let text = std::fs::read_to_string(&path).unwrap();
        let e = read_camera_document(&text, &path, 0).unwrap_err();
        assert_parse(
            &e,
            "c4040z.xml",
            16,
            "cameras/camera/cc",
            "expected a number, found `0,0`",
        );
    }
    let Some(path) = shared_file("dbat/prague2016/sxb/ref/fake-camera-positions.txt") else {
        return;
    };
    let eo = read_prior_eo(&path, "label,x,y,z,sxyz", None).unwrap();
    assert_eq!(eo.len(), 4);
    assert_eq!(eo[0].label.as_deref(), Some("8811.jpg"));
    assert_eq!(eo[0].position, Some([999660.44, 112368.17, 1916.55]));
    assert_eq!(eo[3].sigma_position, [Some(0.05); 3]);
    assert_eq!(eo[0].angles_omega_phi_kappa, None);
}
