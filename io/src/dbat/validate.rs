//! The cross-references the reader leaves alone: [`DbatScript::validate`] checks that every
//! image point and prior EO names a known image.

use super::script::DbatScript;
use super::sources::SourceRole;
use crate::text::parse_error;
use crate::IoError;

impl DbatScript {
    /// Checks the references the reader leaves alone: every image point and every prior EO
    /// with an id must name an image of [`Self::images`]. Point ids are not checked: image
    /// points of ids that are neither control nor check points are tie points.
    ///
    /// The error names the first offending record (file, line, field `im` or `id`) and how
    /// many records name unknown images in all, with the first few unknown ids.
    pub fn validate(&self) -> Result<(), IoError> {
        let known: std::collections::HashSet<u64> = self.images.iter().map(|i| i.id).collect();
        let mut unknown_ids: Vec<u64> = Vec::new();
        let mut first: Option<(usize, usize, &'static str, u64)> = None;
        let mut count = 0usize;
        let mut note = |source: usize, line: usize, field: &'static str, id: u64| {
            count += 1;
            if !unknown_ids.contains(&id) {
                unknown_ids.push(id);
            }
            if first.is_none() {
                first = Some((source, line, field, id));
            }
        };
        for p in &self.image_points {
            if !known.contains(&p.image_id) {
                note(p.source, p.line, "im", p.image_id);
            }
        }
        for e in &self.prior_eo {
            if let Some(id) = e.id.filter(|id| !known.contains(id)) {
                note(e.source, e.line, "id", id);
            }
        }
        let Some((source, line, field, id)) = first else {
            return Ok(());
        };
        let file = self.source_name(source);
        let images_file = self
            .sources
            .iter()
            .find(|s| s.role == SourceRole::Images)
            .map(|s| s.path.display().to_string())
            .unwrap_or_else(|| "the images list".to_owned());
        unknown_ids.sort_unstable();
        let shown: Vec<String> = unknown_ids.iter().take(10).map(u64::to_string).collect();
        let more = if unknown_ids.len() > 10 { ", …" } else { "" };
        Err(parse_error(
            &file,
            line,
            field,
            format!(
                "unknown image id {id} (not in `{images_file}`); {count} record(s) name unknown \
                 images, ids {}{more}",
                shown.join(", ")
            ),
        ))
    }

    /// The display name of `sources[source]` (the XML's if out of range).
    fn source_name(&self, source: usize) -> String {
        self.sources
            .get(source)
            .map(|s| s.path.display().to_string())
            .unwrap_or_else(|| self.path.display().to_string())
    }
}
