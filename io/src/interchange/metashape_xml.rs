//! Agisoft Metashape camera-calibration XML (Tools › Camera Calibration › Export, "Agisoft
//! Camera Calibration (*.xml)"):
//!
//! ```text
//! <?xml version="1.0" encoding="UTF-8"?>
//! <calibration>
//!   <projection>frame</projection>
//!   <width>6000</width>
//!   <height>4000</height>
//!   <f>6282.0512820512822</f>
//!   <cx>8.4487179487178</cx>
//!   <cy>-5.641025641026</cy>
//!   <b1>0.75</b1>
//!   <b2>-0.3</b2>
//!   <k1>-0.0723</k1>
//!   <k2>0.0312</k2>
//!   <k3>-0.00021</k3>
//!   <p1>-3.7e-06</p1>
//!   <p2>1.1e-05</p2>
//!   <date>2024-03-12T09:21:07Z</date>
//! </calibration>
//! ```
//!
//! The model and its units are [`MetashapeCamera`]'s (Metashape manual, Appendix C, frame
//! cameras): f, cx, cy, b1, b2 in px with `(cx, cy)` the principal point's **offset from the
//! image centre**, K and P unitless, and **Metashape's P1/P2 swapped against OpenCV's** (P1
//! multiplies `r² + 2x²` in x'). Values are stored as in the file; nothing is converted.
//!
//! **Read**: the standalone file above, and the `<calibration type="frame" class="adjusted">`
//! element with `<resolution width=".." height=".."/>` of a Metashape cameras export
//! (`<document>…<sensor>…<calibration>`; with several sensors or calibrations, the file must
//! hold exactly one adjusted calibration, or exactly one calibration). `width`, `height` and
//! `f` are required; `cx`, `cy`, `b1`, `b2`, `k1`–`k4`, `p1`–`p4` default to 0; other elements
//! (`date`, covariance, …) are ignored. A projection other than `frame` (fisheye, spherical,
//! cylindrical) and PhotoScan ≤ 1.2's `fx`/`fy`/`skew` layout are errors.
//!
//! **Write**: the standalone layout, elements `k4`, `p3`, `p4`, `b1`, `b2` only when non-zero,
//! values in the shortest form that reads back bit-exactly, atomically.
//!
//! Errors name file, line and element path, e.g.
//!
//! ```text
//! camera.xml:6: field `calibration/f`: expected a number, found `abc`
//! camera.xml:2: field `calibration/height`: missing element `height`
//! ```

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use orient_calib::model_conversion::{metashape_param, MetashapeCamera, PixelRayModel};
use roxmltree::{Document, Node};

use super::{invalid, shortest};
use crate::text::{number, parse_error, show, unsigned};
use crate::xml::{parse_xml, read_xml_text};
use crate::{write_atomically, IoError};

/// Reads a Metashape calibration XML. Errors name `path`, the line and the element.
pub fn read_metashape_calibration(path: &Path) -> Result<MetashapeCamera, IoError> {
    let file = path.display().to_string();
    let text = read_xml_text(path, &file)?;
    parse_metashape_calibration(&text, &file)
}

/// Parses the text of a Metashape calibration XML; `file` names it in errors.
pub fn parse_metashape_calibration(text: &str, file: &str) -> Result<MetashapeCamera, IoError> {
    let doc = parse_xml(text, file)?;
    let line_of = |node: Node<'_, '_>| doc.text_pos_at(node.range().start).row as usize;
    let calibration = find_calibration(&doc, file, line_of)?;
    let cal_line = line_of(calibration);

    let mut children: HashMap<&str, Node<'_, '_>> = HashMap::new();
    for child in calibration.children().filter(Node::is_element) {
        let name = child.tag_name().name();
        if let Some(first) = children.insert(name, child) {
            return Err(parse_error(
                file,
                line_of(child),
                format!("calibration/{name}"),
                format!(
                    "duplicate element `{name}` (first on line {})",
                    line_of(first)
                ),
            ));
        }
    }
    for old in ["fx", "fy", "skew"] {
        if let Some(node) = children.get(old) {
            return Err(parse_error(
                file,
                line_of(*node),
                format!("calibration/{old}"),
                "PhotoScan ≤ 1.2 layout (fx, fy, skew) is not supported: re-export the calibration from Metashape (f, b1, b2)",
            ));
        }
    }
    let projection = match children.get("projection") {
        Some(node) => Some((node.text().unwrap_or("").trim(), line_of(*node))),
        None => calibration.attribute("type").map(|t| (t.trim(), cal_line)),
    };
    if let Some((projection, line)) = projection {
        if projection != "frame" {
            return Err(parse_error(
                file,
                line,
                "calibration/projection",
                format!(
                    "projection `{}` is not supported: only frame cameras",
                    show(projection)
                ),
            ));
        }
    }

    let text_of = |name: &str| -> Option<(&str, usize)> {
        children
            .get(name)
            .map(|n| (n.text().unwrap_or("").trim(), line_of(*n)))
    };
    let resolution = children.get("resolution").copied();
    let mut size = [0u32; 2];
    for (k, name) in ["width", "height"].into_iter().enumerate() {
        let field = format!("calibration/{name}");
        let (token, line) = match (text_of(name), resolution) {
            (Some(t), _) => t,
            (None, Some(r)) => match r.attribute(name) {
                Some(v) => (v.trim(), line_of(r)),
                None => {
                    return Err(parse_error(
                        file,
                        line_of(r),
                        format!("calibration/resolution/@{name}"),
                        format!("missing attribute `{name}`"),
                    ))
                }
            },
            (None, None) => {
                return Err(parse_error(
                    file,
                    cal_line,
                    field,
                    format!("missing element `{name}`"),
                ))
            }
        };
        let value = unsigned(file, line, &field, token)?;
        size[k] = u32::try_from(value)
            .ok()
            .filter(|&v| v > 0)
            .ok_or_else(|| {
                parse_error(
                    file,
                    line,
                    &field,
                    format!("must be between 1 and {} px, found {value}", u32::MAX),
                )
            })?;
    }
    let mut v = [0.0; metashape_param::SIZE];
    for (k, name) in metashape_param::NAMES.iter().enumerate() {
        let field = format!("calibration/{name}");
        match text_of(name) {
            Some((token, line)) => v[k] = number(file, line, &field, token)?,
            None if k == metashape_param::F => {
                return Err(parse_error(file, cal_line, field, "missing element `f`"))
            }
            None => {}
        }
    }
    let camera = MetashapeCamera {
        image_size_px: size,
        f: v[metashape_param::F],
        cx: v[metashape_param::CX],
        cy: v[metashape_param::CY],
        b1: v[metashape_param::B1],
        b2: v[metashape_param::B2],
        k: [
            v[metashape_param::K1],
            v[metashape_param::K2],
            v[metashape_param::K3],
            v[metashape_param::K4],
        ],
        p: [
            v[metashape_param::P1],
            v[metashape_param::P2],
            v[metashape_param::P3],
            v[metashape_param::P4],
        ],
    };
    camera.validate().map_err(|e| {
        let line = text_of("f").map_or(cal_line, |t| t.1);
        parse_error(file, line, "calibration/f", e.to_string())
    })?;
    Ok(camera)
}

/// The `<calibration>` element: the root, or the one (adjusted) calibration of a document.
fn find_calibration<'a, 'input>(
    doc: &'a Document<'input>,
    file: &str,
    line_of: impl Fn(Node<'_, '_>) -> usize,
) -> Result<Node<'a, 'input>, IoError> {
    let root = doc.root_element();
    if root.tag_name().name() == "calibration" {
        return Ok(root);
    }
    let all: Vec<Node<'a, 'input>> = root
        .descendants()
        .filter(|n| n.is_element() && n.tag_name().name() == "calibration")
        .collect();
    let adjusted: Vec<Node<'a, 'input>> = all
        .iter()
        .copied()
        .filter(|n| n.attribute("class") == Some("adjusted"))
        .collect();
    match (adjusted.as_slice(), all.as_slice()) {
        ([one], _) | ([], [one]) => Ok(*one),
        ([], []) => Err(parse_error(
            file,
            line_of(root),
            "calibration",
            format!(
                "no <calibration> element (root element `{}`)",
                show(root.tag_name().name())
            ),
        )),
        _ => Err(parse_error(
            file,
            line_of(root),
            "calibration",
            format!(
                "{} calibrations ({} adjusted): export the calibration of one sensor",
                all.len(),
                adjusted.len()
            ),
        )),
    }
}

/// Writes `camera` as a Metashape calibration XML (module doc), atomically.
pub fn write_metashape_calibration(path: &Path, camera: &MetashapeCamera) -> Result<(), IoError> {
    let text = format_metashape_calibration(camera, &path.display().to_string())?;
    write_atomically(path, text.as_bytes())
}

/// The text [`write_metashape_calibration`] writes; `file` names the target in errors.
pub fn format_metashape_calibration(
    camera: &MetashapeCamera,
    file: &str,
) -> Result<String, IoError> {
    camera
        .validate()
        .map_err(|e| invalid(file, "calibration", e.to_string()))?;
    let v = camera.parameters();
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<calibration>\n");
    out.push_str("  <projection>frame</projection>\n");
    let _ = writeln!(out, "  <width>{}</width>", camera.image_size_px[0]);
    let _ = writeln!(out, "  <height>{}</height>", camera.image_size_px[1]);
    use metashape_param as m;
    let order = [
        m::F,
        m::CX,
        m::CY,
        m::B1,
        m::B2,
        m::K1,
        m::K2,
        m::K3,
        m::K4,
        m::P1,
        m::P2,
        m::P3,
        m::P4,
    ];
    let optional = [m::B1, m::B2, m::K4, m::P3, m::P4];
    for k in order {
        if optional.contains(&k) && v[k] == 0.0 {
            continue;
        }
        let name = m::NAMES[k];
        let _ = writeln!(out, "  <{name}>{}</{name}>", shortest(v[k]));
    }
    out.push_str("</calibration>\n");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::temp_dir;

    /// As Metashape 2.1 exports it (Tools › Camera Calibration › Export).
    const STANDALONE: &str = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>
<calibration>
  <projection>frame</projection>
  <width>6000</width>
  <height>4000</height>
  <f>6282.0512820512822</f>
  <cx>8.4487179487178</cx>
  <cy>-5.6410256410260</cy>
  <b1>0.75</b1>
  <b2>-0.3</b2>
  <k1>-0.0723</k1>
  <k2>0.0312</k2>
  <k3>-0.00021</k3>
  <p1>-3.7e-06</p1>
  <p2>1.1e-05</p2>
  <date>2024-03-12T09:21:07Z</date>
</calibration>
";

    /// The sensor part of a Metashape cameras export (File › Export › Cameras, XML).
    const DOCUMENT: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<document version="2.0.0">
  <chunk label="Chunk 1" enabled="true">
    <sensors next_id="1">
      <sensor id="0" label="ILCE-6000 (16mm)" type="frame">
        <resolution width="6000" height="4000"/>
        <property name="pixel_width" value="0.0039"/>
        <calibration type="frame" class="initial">
          <resolution width="6000" height="4000"/>
          <f>4102.5641025641025</f>
        </calibration>
        <calibration type="frame" class="adjusted">
          <resolution width="6000" height="4000"/>
          <f>4110.9276</f>
          <cx>15.06484921721751</cx>
          <cy>18.666422272474204</cy>
          <k1>0.020779613732155765</k1>
          <k2>-0.07437917334021335</k2>
          <k3>0.092287814089154596</k3>
          <p1>0.0015838090169121772</p1>
          <p2>0.001715584978710574</p2>
        </calibration>
      </sensor>
    </sensors>
  </chunk>
</document>
"#;

    fn assert_parse_error(text: &str, line: usize, field: &str, message_part: &str) {
        let e = parse_metashape_calibration(text, "camera.xml").unwrap_err();
        let IoError::Parse {
            line: l,
            field: f,
            message,
            ..
        } = &e
        else {
            panic!("not a parse error: {e}");
        };
        assert_eq!((*l, f.as_str()), (line, field), "{e}");
        assert!(message.contains(message_part), "{e}");
    }

    #[test]
    fn reads_a_standalone_calibration_as_metashape_exports_it() {
        let c = parse_metashape_calibration(STANDALONE, "camera.xml").unwrap();
        assert_eq!(c.image_size_px, [6000, 4000]);
        assert_eq!(c.f, 6282.051282051282);
        assert_eq!((c.cx, c.cy), (8.4487179487178, -5.6410256410260));
        assert_eq!((c.b1, c.b2), (0.75, -0.3));
        assert_eq!(c.k, [-0.0723, 0.0312, -0.00021, 0.0]);
        assert_eq!(c.p, [-3.7e-6, 1.1e-5, 0.0, 0.0]);
    }

    #[test]
    fn reads_the_adjusted_calibration_of_a_cameras_export() {
        let c = parse_metashape_calibration(DOCUMENT, "cameras.xml").unwrap();
        assert_eq!(c.image_size_px, [6000, 4000]);
        assert_eq!(c.f, 4110.9276);
        assert_eq!(c.p[1], 0.001715584978710574);
    }

    #[test]
    fn writes_what_it_reads_bit_exactly() {
        let mut camera = parse_metashape_calibration(STANDALONE, "camera.xml").unwrap();
        camera.k[3] = 1.5e-7;
        camera.p[2] = 0.01;
        let dir = temp_dir("metashape-xml");
        let path = dir.join("camera.xml");
        write_metashape_calibration(&path, &camera).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains("<projection>frame</projection>\n  <width>6000</width>"),
            "{text}"
        );
        assert!(
            text.contains("<k4>1.5e-7</k4>") && !text.contains("<p4>"),
            "{text}"
        );
        assert_eq!(read_metashape_calibration(&path).unwrap(), camera);
    }

    #[test]
    fn bad_input_names_line_and_element() {
        assert_parse_error(
            &STANDALONE.replace("<height>4000</height>", ""),
            2,
            "calibration/height",
            "missing element `height`",
        );
        assert_parse_error(
            &STANDALONE.replace("<f>6282.0512820512822</f>", "<f>abc</f>"),
            6,
            "calibration/f",
            "expected a number, found `abc`",
        );
        assert_parse_error(
            &STANDALONE.replace("<projection>frame", "<projection>fisheye"),
            3,
            "calibration/projection",
            "`fisheye` is not supported",
        );
        assert_parse_error(
            &STANDALONE.replace("<b1>0.75</b1>", "<k1>0.1</k1>"),
            11,
            "calibration/k1",
            "duplicate element `k1` (first on line 9)",
        );
        assert_parse_error(
            &STANDALONE.replace("<f>6282.0512820512822</f>", "<fx>6282</fx><fy>6282</fy>"),
            6,
            "calibration/fx",
            "PhotoScan",
        );
        assert_parse_error(
            &STANDALONE.replace("<f>6282.0512820512822</f>", "<f>-1</f>"),
            6,
            "calibration/f",
            "must be finite and > 0",
        );
        assert_parse_error(
            &DOCUMENT.replace("class=\"initial\"", "class=\"adjusted\""),
            2,
            "calibration",
            "2 calibrations (2 adjusted)",
        );
        let e = parse_metashape_calibration("<calibration><f>1</f>", "camera.xml").unwrap_err();
        assert!(matches!(e, IoError::Xml { line: 1, .. }), "{e}");
    }
}
