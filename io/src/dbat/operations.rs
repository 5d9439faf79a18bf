//! The `<operations>` section: DBAT's operations in order ([`OperationKind`]; unknown ones
//! kept), with the parameter groups of `set_initial_values` / `set_bundle_estimate_params`.

use roxmltree::Node;

use super::nodes::{attributes_of, element_path, elements, inner_source, tag, Ctx};
use crate::text::show;
use crate::IoError;

/// One `<operation>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Operation {
    /// 1-based line of `<operation>`.
    pub line: usize,
    /// The attributes of `<operation>` as written (e.g. `min_rays`).
    pub attributes: Vec<(String, String)>,
    pub kind: OperationKind,
}

/// What an operation does. The names are DBAT's; unknown ones are kept, not rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum OperationKind {
    /// `<operation min_rays="2">check_ray_count</operation>`: every non-control object point
    /// must be seen in at least `min_rays` images (DBAT's default 2).
    CheckRayCount { min_rays: Option<u32> },
    /// `<set_initial_values>`: where initial values come from (`default`, `loaded`, …).
    SetInitialValues(ParamGroups),
    /// `<set_bundle_estimate_params>`: which parameters the bundle estimates.
    SetBundleEstimateParams(ParamGroups),
    /// `spatial_resection` of every image from the control points.
    SpatialResection,
    /// `forward_intersection` of every object point.
    ForwardIntersection,
    /// `bundle_adjustment` (its attributes, if any, are in [`Operation::attributes`]).
    BundleAdjustment,
    /// Any other operation: a text operation `<operation>name</operation>` (empty
    /// `attributes`, `children`), or a structured one `<operation><name …>…</name>`
    /// with that element's attributes and the XML source of its content.
    Other {
        name: String,
        attributes: Vec<(String, String)>,
        children: String,
    },
}

/// The `io`, `eo` and `op` children of `set_initial_values` / `set_bundle_estimate_params`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamGroups {
    pub io: Option<ParamSetting>,
    pub eo: Option<ParamSetting>,
    pub op: Option<ParamSetting>,
}

/// One group setting: either plain text (`<io>loaded</io>`, `<io>false</io>`) or a map of
/// parameter → value (`<io><all>true</all><skew>false</skew></io>`), in document order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ParamSetting {
    Value(String),
    Map(Vec<(String, String)>),
}

impl ParamSetting {
    /// The value of `key` in a map setting.
    pub fn get(&self, key: &str) -> Option<&str> {
        match self {
            ParamSetting::Value(_) => None,
            ParamSetting::Map(entries) => entries
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.as_str()),
        }
    }
}

impl<'a, 'input> Ctx<'a, 'input> {
    pub(super) fn operations(&self, node: Node<'_, '_>) -> Result<Vec<Operation>, IoError> {
        let mut ops = Vec::new();
        for child in elements(node) {
            if tag(child) != "operation" {
                return Err(self.unknown_element(child, "operations", &["operation", "c"]));
            }
            ops.push(self.operation(child)?);
        }
        Ok(ops)
    }

    pub(super) fn operation(&self, node: Node<'_, '_>) -> Result<Operation, IoError> {
        let line = self.line(node);
        let attributes = attributes_of(node);
        let structured: Vec<Node> = elements(node).collect();
        let kind = match structured.as_slice() {
            [] => {
                let name = self.leaf_text(node)?;
                match name.as_str() {
                    "check_ray_count" => {
                        let min_rays = match node.attribute("min_rays") {
                            None => None,
                            Some(v) => Some(v.trim().parse::<u32>().map_err(|_| {
                                self.attr_error(
                                    node,
                                    "min_rays",
                                    format!("expected a non-negative integer, found `{}`", show(v)),
                                )
                            })?),
                        };
                        OperationKind::CheckRayCount { min_rays }
                    }
                    "spatial_resection" => OperationKind::SpatialResection,
                    "forward_intersection" => OperationKind::ForwardIntersection,
                    "bundle_adjustment" => OperationKind::BundleAdjustment,
                    "" => {
                        return Err(self.error(node, element_path(node), "an empty `<operation>`"))
                    }
                    _ => OperationKind::Other {
                        name,
                        attributes: Vec::new(),
                        children: String::new(),
                    },
                }
            }
            [op] => {
                let has_text = node
                    .children()
                    .any(|n| n.is_text() && !n.text().unwrap_or("").trim().is_empty());
                if has_text {
                    return Err(self.error(
                        node,
                        element_path(node),
                        format!("text beside the element `<{}>` of the operation", tag(*op)),
                    ));
                }
                match tag(*op) {
                    "set_initial_values" => {
                        OperationKind::SetInitialValues(self.param_groups(*op)?)
                    }
                    "set_bundle_estimate_params" => {
                        OperationKind::SetBundleEstimateParams(self.param_groups(*op)?)
                    }
                    name => OperationKind::Other {
                        name: name.to_owned(),
                        attributes: attributes_of(*op),
                        children: inner_source(self.doc, *op),
                    },
                }
            }
            [_, second, ..] => {
                return Err(self.error(
                    *second,
                    element_path(node),
                    "an `<operation>` holds one operation element; found more",
                ))
            }
        };
        Ok(Operation {
            line,
            attributes,
            kind,
        })
    }

    pub(super) fn param_groups(&self, node: Node<'_, '_>) -> Result<ParamGroups, IoError> {
        let mut groups = ParamGroups::default();
        for child in elements(node) {
            let slot = match tag(child) {
                "io" => &mut groups.io,
                "eo" => &mut groups.eo,
                "op" => &mut groups.op,
                _ => return Err(self.unknown_element(child, tag(node), &["io", "eo", "op", "c"])),
            };
            if slot.is_some() {
                return Err(self.error(
                    child,
                    element_path(child),
                    format!("a second `<{}>`", tag(child)),
                ));
            }
            let entries: Vec<Node> = elements(child).collect();
            *slot = Some(if entries.is_empty() {
                ParamSetting::Value(self.leaf_text(child)?)
            } else {
                let has_text = child
                    .children()
                    .any(|n| n.is_text() && !n.text().unwrap_or("").trim().is_empty());
                if has_text {
                    return Err(self.error(
                        child,
                        element_path(child),
                        "text beside parameter elements",
                    ));
                }
                let mut map = Vec::new();
                for e in entries {
                    map.push((tag(e).to_owned(), self.leaf_text(e)?));
                }
                ParamSetting::Map(map)
            });
        }
        Ok(groups)
    }
}
