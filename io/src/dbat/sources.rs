//! The files a script names: what each holds ([`SourceRole`]) and how it was named
//! ([`SourceFile`]: resolved and written path, `<file>` line, `format` and other attributes,
//! the section's filters). Records point back here with their `source` index.

use std::path::PathBuf;

use roxmltree::Node;

use super::filters::PointFilter;
use super::nodes::Ctx;

/// What a file named by the script holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceRole {
    ControlPoints,
    CheckPoints,
    Images,
    ImagePoints,
    PriorEo,
    /// A DBAT camera XML document (`<cameras><file>`).
    Cameras,
}

/// A file named by a `<file>` element.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceFile {
    pub role: SourceRole,
    /// The resolved path that was read.
    pub path: PathBuf,
    /// The path as written in the XML.
    pub raw_path: String,
    /// 1-based line of the `<file>` element in the XML.
    pub line: usize,
    /// The `format` attribute, if any.
    pub format: Option<String>,
    /// The other attributes of `<file>` (`sxy`, `units`, …) as written.
    pub attributes: Vec<(String, String)>,
    /// The `<filter>` elements of the section (control and check points), in order; they
    /// apply to all files of the section and are recorded on each.
    pub filters: Vec<PointFilter>,
}

impl<'a, 'input> Ctx<'a, 'input> {
    pub(super) fn source_file(
        &self,
        node: Node<'_, '_>,
        role: SourceRole,
        raw_path: String,
        path: PathBuf,
    ) -> SourceFile {
        SourceFile {
            role,
            path,
            raw_path,
            line: self.line(node),
            format: node.attribute("format").map(str::to_owned),
            attributes: node
                .attributes()
                .filter(|a| a.name() != "format")
                .map(|a| (a.name().to_owned(), a.value().to_owned()))
                .collect(),
            filters: Vec::new(),
        }
    }
}
