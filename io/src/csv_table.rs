//! The CSV tables `orient` writes for other programs (orientations, object points, residuals):
//! `#` comment lines stating the conventions, one header line of identifiers with units
//! (`x_m`, `omega_deg`), then one record per row, written and read by the `csv` crate (quoting
//! of names with commas or quotes). Numbers in Rust's shortest round-trip form, so a table reads
//! back bit-exactly; an empty field is a value that does not exist (a σ not estimated).

use std::path::Path;

use crate::text::{parse_error, read_text};
use crate::IoError;

/// A finite number in the shortest form that reads back bit-exactly; empty for `None`.
pub(crate) fn number(value: Option<f64>) -> String {
    value.map_or_else(String::new, |v| format!("{v:?}"))
}

/// The document: `comments` (each written after `# `), the header, the rows.
///
/// # Errors
/// [`IoError::Invalid`] naming `file` and the column when a row has the wrong length.
pub(crate) fn csv_document(
    file: &str,
    comments: &[String],
    header: &[&str],
    rows: &[Vec<String>],
) -> Result<Vec<u8>, IoError> {
    let mut out = Vec::new();
    for c in comments {
        out.extend_from_slice(format!("# {c}\n").as_bytes());
    }
    let invalid = |message: String| IoError::Invalid {
        file: file.to_string(),
        field: "(table)".to_string(),
        message,
    };
    {
        let mut w = csv::WriterBuilder::new().from_writer(&mut out);
        w.write_record(header).map_err(|e| invalid(e.to_string()))?;
        for row in rows {
            if row.len() != header.len() {
                return Err(invalid(format!(
                    "a row of {} fields for {} columns",
                    row.len(),
                    header.len()
                )));
            }
            w.write_record(row).map_err(|e| invalid(e.to_string()))?;
        }
        w.flush().map_err(|e| invalid(e.to_string()))?;
    }
    Ok(out)
}

/// A table read back: the header and the records with their 1-based lines.
pub(crate) struct CsvTable {
    pub file: String,
    pub header: Vec<String>,
    pub rows: Vec<(usize, Vec<String>)>,
}

/// Reads a table of [`csv_document`]'s form whose header starts with `required` columns.
///
/// # Errors
/// [`IoError::Parse`] naming the file, line and field: not CSV, a missing column, a record of
/// the wrong length.
pub(crate) fn read_csv_table(path: &Path, required: &[&str]) -> Result<CsvTable, IoError> {
    let file = path.display().to_string();
    let text = read_text(path)?;
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .has_headers(true)
        .from_reader(text.as_bytes());
    let line_of = |p: Option<&csv::Position>| p.map_or(1, |p| p.line() as usize);
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| parse_error(&file, line_of(e.position()), "(header)", e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    for (k, name) in required.iter().enumerate() {
        if header.get(k).map(String::as_str) != Some(*name) {
            return Err(parse_error(
                &file,
                1,
                *name,
                format!(
                    "column {} must be `{name}`, the header is {header:?}",
                    k + 1
                ),
            ));
        }
    }
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record
            .map_err(|e| parse_error(&file, line_of(e.position()), "(record)", e.to_string()))?;
        let line = line_of(record.position());
        rows.push((line, record.iter().map(str::to_string).collect()));
    }
    Ok(CsvTable { file, header, rows })
}

impl CsvTable {
    /// Field `column` of a record: a finite number, or `None` when empty.
    pub fn optional(
        &self,
        line: usize,
        row: &[String],
        column: &str,
    ) -> Result<Option<f64>, IoError> {
        let k = self
            .header
            .iter()
            .position(|h| h == column)
            .ok_or_else(|| parse_error(&self.file, 1, column, "no such column".to_string()))?;
        let text = row.get(k).map_or("", |s| s.trim());
        if text.is_empty() {
            return Ok(None);
        }
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(parse_error(
                &self.file,
                line,
                column,
                format!("expected a finite number, found `{text}`"),
            )),
        }
    }

    /// Field `column` of a record: a finite number.
    pub fn number(&self, line: usize, row: &[String], column: &str) -> Result<f64, IoError> {
        self.optional(line, row, column)?
            .ok_or_else(|| parse_error(&self.file, line, column, "empty".to_string()))
    }

    /// Three columns as numbers, all given or all empty.
    pub fn optional3(
        &self,
        line: usize,
        row: &[String],
        columns: [&str; 3],
    ) -> Result<Option<[f64; 3]>, IoError> {
        let v = [
            self.optional(line, row, columns[0])?,
            self.optional(line, row, columns[1])?,
            self.optional(line, row, columns[2])?,
        ];
        match v {
            [Some(a), Some(b), Some(c)] => Ok(Some([a, b, c])),
            [None, None, None] => Ok(None),
            _ => Err(parse_error(
                &self.file,
                line,
                columns[0],
                format!("{columns:?} must be all given or all empty"),
            )),
        }
    }

    /// Three columns as numbers.
    pub fn number3(
        &self,
        line: usize,
        row: &[String],
        columns: [&str; 3],
    ) -> Result<[f64; 3], IoError> {
        self.optional3(line, row, columns)?
            .ok_or_else(|| parse_error(&self.file, line, columns[0], "empty".to_string()))
    }

    /// Field `column` of a record: an unsigned integer id.
    pub fn id(&self, line: usize, row: &[String], column: &str) -> Result<u64, IoError> {
        let k = self
            .header
            .iter()
            .position(|h| h == column)
            .ok_or_else(|| parse_error(&self.file, 1, column, "no such column".to_string()))?;
        self.text(row, k)
            .trim()
            .parse::<u64>()
            .map_err(|e| parse_error(&self.file, line, column, e.to_string()))
    }

    /// Field `k` as text.
    pub fn text<'a>(&self, row: &'a [String], k: usize) -> &'a str {
        row.get(k).map_or("", String::as_str)
    }
}

/// The names of the three coordinate columns of `crs` (`None` for the map frame itself).
pub(crate) fn crs_columns(crs: &orient_ins::crs::Crs) -> Option<[&'static str; 3]> {
    use orient_ins::crs::Crs;
    match crs {
        Crs::Enu => None,
        Crs::Geodetic => Some(["lat_deg", "lon_deg", "h_m"]),
        Crs::Ecef => Some(["ecef_x_m", "ecef_y_m", "ecef_z_m"]),
        Crs::Utm { .. } => Some(["easting_m", "northing_m", "h_m"]),
    }
}
