//! XML documents as text and as a `roxmltree` tree, with the reader's errors mapped to
//! [`IoError::Xml`] (file, 1-based line and column): shared by the DBAT script reader and the
//! Metashape calibration reader.

use std::path::Path;

use roxmltree::Document;

use crate::text::read_bytes;
use crate::IoError;

/// Reads `path` as UTF-8. A missing or unreadable file is [`IoError::Open`] /
/// [`IoError::Read`]; invalid UTF-8 is [`IoError::Xml`] at the line and column of the first
/// invalid byte (`file` names the document in that error).
pub(crate) fn read_xml_text(path: &Path, file: &str) -> Result<String, IoError> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + valid.iter().filter(|&&b| b == b'\n').count();
        let column = 1 + valid.iter().rev().take_while(|&&b| b != b'\n').count();
        IoError::Xml {
            file: file.to_owned(),
            line,
            column,
            message: "the document is not valid UTF-8".to_owned(),
        }
    })
}

/// Parses `text` (a leading byte-order mark is skipped); a malformed document is
/// [`IoError::Xml`] with roxmltree's position and message.
pub(crate) fn parse_xml<'input>(
    text: &'input str,
    file: &str,
) -> Result<Document<'input>, IoError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    Document::parse(text).map_err(|e| {
        let pos = e.pos();
        IoError::Xml {
            file: file.to_owned(),
            line: pos.row as usize,
            column: pos.col as usize,
            message: e.to_string(),
        }
    })
}
