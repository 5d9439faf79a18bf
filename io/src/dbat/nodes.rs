//! Walking DBAT's XML: element children without DBAT's `<c>` comments, element paths
//! (`input/ctrl_pts/file`) for error fields, text and source of a node, and the reading
//! context [`Ctx`] (document, file name, `$HERE`) that turns a node into a `file:line` error.

use roxmltree::{Document, Node};

use crate::text::parse_error;
use crate::IoError;

/// The element children of `node`, without DBAT comments (`<c>`).
pub(super) fn elements<'a, 'input>(
    node: Node<'a, 'input>,
) -> impl Iterator<Item = Node<'a, 'input>> {
    node.children()
        .filter(|n| n.is_element() && n.tag_name().name() != "c")
}

pub(super) fn tag<'a>(node: Node<'a, '_>) -> &'a str {
    node.tag_name().name()
}

/// `input/ctrl_pts/file`: the tags from below the root down to `node`.
pub(super) fn element_path(node: Node<'_, '_>) -> String {
    let mut tags: Vec<&str> = node
        .ancestors()
        .filter(|n| n.is_element() && n.parent().is_some_and(|p| p.is_element()))
        .map(tag)
        .collect();
    tags.reverse();
    if tags.is_empty() {
        tag(node).to_owned()
    } else {
        tags.join("/")
    }
}

pub(super) fn attributes_of(node: Node<'_, '_>) -> Vec<(String, String)> {
    node.attributes()
        .map(|a| (a.name().to_owned(), a.value().to_owned()))
        .collect()
}

/// Text of `node` and its descendants, skipping `<c>`, whitespace collapsed.
pub(super) fn plain_text(node: Node<'_, '_>) -> String {
    fn collect(node: Node<'_, '_>, out: &mut Vec<String>) {
        for child in node.children() {
            if child.is_text() {
                out.extend(
                    child
                        .text()
                        .unwrap_or("")
                        .split_whitespace()
                        .map(str::to_owned),
                );
            } else if child.is_element() && tag(child) != "c" {
                collect(child, out);
            }
        }
    }
    let mut words = Vec::new();
    collect(node, &mut words);
    words.join(" ")
}

/// The XML source of the content of `node` (between its tags), trimmed.
pub(super) fn inner_source<'input>(doc: &Document<'input>, node: Node<'_, 'input>) -> String {
    match (node.first_child(), node.last_child()) {
        (Some(first), Some(last)) => doc.input_text()[first.range().start..last.range().end]
            .trim()
            .to_owned(),
        _ => String::new(),
    }
}

/// The document being read, its display name for errors and its folder.
pub(super) struct Ctx<'a, 'input> {
    pub(super) doc: &'a Document<'input>,
    pub(super) file: &'a str,
    /// The XML's folder, for `$HERE` and relative base directories.
    pub(super) here: String,
}

impl<'a, 'input> Ctx<'a, 'input> {
    pub(super) fn line(&self, node: Node<'_, '_>) -> usize {
        self.doc.text_pos_at(node.range().start).row as usize
    }

    pub(super) fn error(
        &self,
        node: Node<'_, '_>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> IoError {
        parse_error(self.file, self.line(node), field, message)
    }

    /// An error at an attribute of `node` (its own line).
    pub(super) fn attr_error(
        &self,
        node: Node<'_, '_>,
        name: &str,
        message: impl Into<String>,
    ) -> IoError {
        let pos = node
            .attributes()
            .find(|a| a.name() == name)
            .map(|a| a.range().start)
            .unwrap_or(node.range().start);
        parse_error(
            self.file,
            self.doc.text_pos_at(pos).row as usize,
            format!("{}/@{name}", element_path(node)),
            message,
        )
    }

    pub(super) fn unknown_element(
        &self,
        node: Node<'_, '_>,
        parent: &str,
        known: &[&str],
    ) -> IoError {
        self.error(
            node,
            element_path(node),
            format!(
                "unknown element `<{}>` in `<{parent}>` (known: {})",
                tag(node),
                known.join(", ")
            ),
        )
    }

    /// The text of a leaf element (no element children other than `<c>`), trimmed.
    pub(super) fn leaf_text(&self, node: Node<'_, '_>) -> Result<String, IoError> {
        if let Some(child) = elements(node).next() {
            return Err(self.error(
                child,
                element_path(node),
                format!("expected text, found element `<{}>`", tag(child)),
            ));
        }
        let text: String = node
            .children()
            .filter(|n| n.is_text())
            .filter_map(|n| n.text())
            .collect();
        Ok(text.trim().to_owned())
    }
}
