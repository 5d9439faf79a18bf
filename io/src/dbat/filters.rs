//! `<filter id="351,410">keep|remove</filter>` in `<ctrl_pts>` and `<check_pts>`: which ids
//! a section keeps, applied in order as DBAT applies them (see "Check points in sxb" in the
//! module docs of [`crate::dbat`]).

use roxmltree::Node;

use super::nodes::{element_path, Ctx};
use crate::text::show;
use crate::IoError;

/// `<filter id="351,410">keep</filter>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PointFilter {
    pub ids: Vec<u64>,
    pub action: FilterAction,
    /// 1-based line of the `<filter>` element.
    pub line: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterAction {
    /// Keep only the listed ids.
    Keep,
    /// Drop the listed ids.
    Remove,
}

impl<'a, 'input> Ctx<'a, 'input> {
    pub(super) fn filter(&self, node: Node<'_, '_>) -> Result<PointFilter, IoError> {
        let Some(ids_text) = node.attribute("id") else {
            return Err(self.error(
                node,
                format!("{}/@id", element_path(node)),
                "the `<filter>` element has no `id` attribute",
            ));
        };
        let mut ids = Vec::new();
        for token in ids_text
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|t| !t.is_empty())
        {
            match token.parse::<u64>() {
                Ok(id) => ids.push(id),
                Err(_) => {
                    return Err(self.attr_error(
                        node,
                        "id",
                        format!(
                            "expected a list of non-negative integer ids, found `{}`",
                            show(token)
                        ),
                    ))
                }
            }
        }
        let action = match self.leaf_text(node)?.as_str() {
            "keep" => FilterAction::Keep,
            "remove" => FilterAction::Remove,
            other => {
                return Err(self.error(
                    node,
                    element_path(node),
                    format!("unknown filter `{}` (known: keep, remove)", show(other)),
                ))
            }
        };
        Ok(PointFilter {
            ids,
            action,
            line: self.line(node),
        })
    }
}
