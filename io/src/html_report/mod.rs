//! The HTML reports of `--html FILE` (`orient adjust`, `orient calibrate`, `orient ins`): one
//! self-contained page — CSS inline, every figure an inline SVG (`plotters`' SVG backend, text
//! as SVG `<text>`, no fonts or scripts loaded from anywhere), a summary table, each figure
//! with a caption naming what it shows, its frame and its units.
//!
//! | report | module | figures |
//! |---|---|---|
//! | calibration (any adjustment that estimates IO) | [`calibration`] | residual vectors over the frame (all images, per image), radial and decentring distortion with σ band, IO correlation heat map, image coverage |
//! | adjustment (`adjust`, `calibrate`) | [`adjustment`] | plan view of images, points and control with σ ellipses, residuals per image and per group, GPS/INS residuals per strip, largest residuals |
//! | `ins` | [`ins`] | trajectory, σ over time, GNSS outages, sensor estimates |
//!
//! A small inline script checks, once the page has loaded, that every figure has an `<svg>`
//! with a non-empty box and drawn elements, and writes the result with any script error into
//! `<pre id="render-check">` (`figures N bad [ids] errors [messages]`): what the headless
//! browser test reads back. The page is written atomically ([`crate::write_atomically`]).

pub mod adjustment;
pub mod calibration;
pub mod ins;
pub(crate) mod plot;

use std::fmt::Write as _;
use std::path::Path;

use crate::{write_atomically, IoError};

/// One figure: an id (HTML anchor), the SVG and its caption.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub id: String,
    pub svg: String,
    pub caption: String,
}

/// A table: header and rows of cells (text, escaped when written).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    pub caption: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// A section of the page: heading, tables, figures (a `compact` section lays its figures out
/// in a grid, e.g. one small figure per image).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Section {
    pub heading: String,
    pub note: String,
    pub tables: Vec<Table>,
    pub figures: Vec<Figure>,
    pub compact: bool,
}

/// A report page.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Page {
    pub title: String,
    /// `(quantity, value)` rows of the summary table.
    pub summary: Vec<(String, String)>,
    pub sections: Vec<Section>,
}

/// A figure `id` from a drawing result; a drawing error names the figure.
pub(crate) fn figure(
    id: &str,
    svg: Result<String, String>,
    caption: impl Into<String>,
) -> Result<Figure, IoError> {
    let svg = svg.map_err(|message| IoError::Plot {
        figure: id.to_string(),
        message,
    })?;
    Ok(Figure {
        id: id.to_string(),
        svg,
        caption: caption.into(),
    })
}

/// `text` with `&`, `<`, `>`, `"` escaped for HTML.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:sans-serif;margin:24px auto;max-width:1180px;color:#222}\
h1{font-size:24px}h2{font-size:19px;border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:32px}\
table{border-collapse:collapse;margin:8px 0 16px}td,th{border:1px solid #ccc;padding:3px 8px;\
font-size:13px;text-align:left}th{background:#f0f0f0}caption{text-align:left;font-weight:bold;\
padding:4px 0}figure{margin:12px 0;display:inline-block;vertical-align:top}\
figcaption{font-size:13px;max-width:900px;margin-top:4px}.grid figure{margin:4px}\
.grid figcaption{font-size:11px}.note{font-size:13px;color:#444}#render-check{display:none}";

/// The check script (module doc): it runs at `load`, after every SVG is laid out.
const CHECK_SCRIPT: &str = "<script>\nvar reportErrors=[];\
window.addEventListener('error',function(e){reportErrors.push(String(e.message));});\
window.addEventListener('load',function(){var figs=document.querySelectorAll('figure');\
var bad=[];figs.forEach(function(f){var s=f.querySelector('svg');\
var r=s?s.getBoundingClientRect():null;\
if(!s||r.width<20||r.height<20||s.querySelectorAll('line,polyline,polygon,rect,circle,path,text').length<3){bad.push(f.id);}});\
var out=document.getElementById('render-check');\
out.textContent='figures '+figs.length+' bad ['+bad.join(',')+'] errors ['+reportErrors.join(';')+']';});\n\
</script>\n";

/// The page as one HTML document.
pub fn render_page(page: &Page) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n{CHECK_SCRIPT}</head>\n<body>\n<h1>{}</h1>\n",
        escape(&page.title),
        escape(&page.title)
    );
    let summary = Table {
        caption: "Summary".into(),
        header: vec!["quantity".into(), "value".into()],
        rows: page
            .summary
            .iter()
            .map(|(k, v)| vec![k.clone(), v.clone()])
            .collect(),
    };
    write_table(&mut h, &summary);
    let _ = writeln!(h, "<p class=\"note\">Contents: {}</p>", {
        let links: Vec<String> = page
            .sections
            .iter()
            .enumerate()
            .map(|(k, s)| format!("<a href=\"#s{k}\">{}</a>", escape(&s.heading)))
            .collect();
        links.join(" · ")
    });
    for (k, s) in page.sections.iter().enumerate() {
        let _ = writeln!(h, "<h2 id=\"s{k}\">{}</h2>", escape(&s.heading));
        if !s.note.is_empty() {
            let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(&s.note));
        }
        for t in &s.tables {
            write_table(&mut h, t);
        }
        if s.compact {
            h.push_str("<div class=\"grid\">\n");
        }
        for f in &s.figures {
            let _ = writeln!(
                h,
                "<figure id=\"{}\">\n{}\n<figcaption>{}</figcaption>\n</figure>",
                escape(&f.id),
                f.svg,
                escape(&f.caption)
            );
        }
        if s.compact {
            h.push_str("</div>\n");
        }
    }
    h.push_str("<pre id=\"render-check\">not run</pre>\n</body>\n</html>\n");
    h
}

fn write_table(h: &mut String, t: &Table) {
    h.push_str("<table>\n");
    if !t.caption.is_empty() {
        let _ = writeln!(h, "<caption>{}</caption>", escape(&t.caption));
    }
    h.push_str("<tr>");
    for c in &t.header {
        let _ = write!(h, "<th>{}</th>", escape(c));
    }
    h.push_str("</tr>\n");
    for r in &t.rows {
        h.push_str("<tr>");
        for c in r {
            let _ = write!(h, "<td>{}</td>", escape(c));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}

/// Writes `page` to `path` atomically (nothing half-written on error).
pub fn write_page(path: &Path, page: &Page) -> Result<(), IoError> {
    write_atomically(path, render_page(page).as_bytes())
}

/// `v ± σ` with `digits` decimals (σ `None`: the value alone).
pub(crate) fn with_sigma(v: f64, sigma: Option<f64>, digits: usize) -> String {
    match sigma {
        Some(s) => format!("{v:.digits$} ± {s:.digits$}"),
        None => format!("{v:.digits$} (fixed)"),
    }
}

/// The root mean square of `values` (0 for none).
pub(crate) fn rms(values: impl IntoIterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        sum += v * v;
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        (sum / n as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_escapes_text_and_carries_the_check() {
        let page = Page {
            title: "a <b> & c".into(),
            summary: vec![("σ0".into(), "1.0".into())],
            sections: vec![Section {
                heading: "S".into(),
                figures: vec![Figure {
                    id: "f1".into(),
                    svg: "<svg></svg>".into(),
                    caption: "x < y".into(),
                }],
                ..Section::default()
            }],
        };
        let html = render_page(&page);
        assert!(html.contains("<h1>a &lt;b&gt; &amp; c</h1>"));
        assert!(html.contains("<figcaption>x &lt; y</figcaption>"));
        assert!(html.contains("<pre id=\"render-check\">"));
        assert!(!html.contains("src=") && !html.contains("href=\"http"));
    }

    #[test]
    fn rms_and_sigma_text() {
        assert_eq!(rms([3.0, 4.0]), (12.5f64).sqrt());
        assert_eq!(rms([]), 0.0);
        assert_eq!(with_sigma(1.23456, Some(0.001), 3), "1.235 ± 0.001");
        assert_eq!(with_sigma(2.0, None, 1), "2.0 (fixed)");
    }
}
