//! Paths in a script: `$HERE`/`$HOME` substitution, base directories ([`ScriptDir`]),
//! DBAT's absolute-path rule, and opening the table a `<file>` element names (see "Paths" in
//! the module docs of [`crate::dbat`]).

use std::path::PathBuf;

use roxmltree::Node;

use super::nodes::{element_path, Ctx};
use crate::text::{read_text, show};
use crate::IoError;

/// A directory of the script: the attribute as written and as resolved.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScriptDir {
    /// The attribute as written (`$HERE`, `$DBAT`, …); `None` if absent.
    pub raw: Option<String>,
    /// After substitution of `$HERE`/`$HOME` and making it absolute or relative to the XML's
    /// folder; `$DBAT` stays in the string.
    pub resolved: String,
}

impl<'a, 'input> Ctx<'a, 'input> {
    pub(super) fn substitute(&self, raw: &str) -> String {
        let mut s = raw.trim().replace("$HERE", &self.here);
        if s.contains("$HOME") {
            if let Some(home) = std::env::var_os("HOME") {
                s = s.replace("$HOME", &home.to_string_lossy());
            }
        }
        s
    }

    /// A base directory attribute: substituted, and relative to the XML's folder unless
    /// absolute or starting with a `$` variable.
    pub(super) fn resolve_dir(&self, raw: Option<&str>) -> ScriptDir {
        let resolved = match raw {
            None => self.here.clone(),
            Some(raw) => {
                let s = self.substitute(raw);
                // `$HERE/…` and `$HOME/…` are complete once substituted, even when the XML
                // was named by a relative path.
                if is_absolute(&s) || s.starts_with('$') || raw.trim_start().starts_with('$') {
                    s
                } else if s.is_empty() {
                    self.here.clone()
                } else {
                    join(&self.here, &s)
                }
            }
        };
        ScriptDir {
            raw: raw.map(str::to_owned),
            resolved,
        }
    }

    pub(super) fn resolve_file(&self, raw: &str, base: &str) -> String {
        let s = self.substitute(raw);
        if is_absolute(&s) || s.starts_with('$') || raw.trim_start().starts_with('$') {
            s
        } else {
            join(base, &s)
        }
    }

    /// Resolves and reads the table named by a `<file>` element.
    pub(super) fn read_named(
        &self,
        node: Node<'_, '_>,
        base: &str,
    ) -> Result<(String, PathBuf, String), IoError> {
        let raw = self.leaf_text(node)?;
        if raw.is_empty() {
            return Err(self.error(node, element_path(node), "the element names no file"));
        }
        let resolved = self.resolve_file(&raw, base);
        if resolved.contains('$') {
            return Err(self.error(
                node,
                element_path(node),
                format!(
                    "path `{}` still has a `$` variable after substitution (orient resolves \
                     $HERE and $HOME, not $DBAT)",
                    show(&resolved)
                ),
            ));
        }
        let path = PathBuf::from(&resolved);
        let text = read_text(&path).map_err(|e| match e {
            IoError::Open { path, source } => IoError::MissingFile {
                file: self.file.to_owned(),
                line: self.line(node),
                element: element_path(node),
                path,
                source,
            },
            other => other,
        })?;
        Ok((raw, path, text))
    }
}

pub(super) fn is_absolute(path: &str) -> bool {
    let b = path.as_bytes();
    path.starts_with('/')
        || path.starts_with('\\')
        || (b.len() >= 2 && b[0].is_ascii_alphabetic() && b[1] == b':')
}

pub(super) fn join(base: &str, rel: &str) -> String {
    if base.is_empty() {
        rel.to_owned()
    } else if base.ends_with('/') || base.ends_with('\\') {
        format!("{base}{rel}")
    } else {
        format!("{base}/{rel}")
    }
}
