//! Line-oriented helpers shared by the text readers of this crate (DBAT CSV tables,
//! PhotoModeler exports): reading a file, numbering its lines, splitting records and parsing
//! numbers with file/line/field context.

use std::path::Path;

use crate::IoError;

/// Reads `path` as text. Invalid UTF-8 is replaced (U+FFFD) rather than rejected, so that a
/// Latin-1 label or image path does not make a whole table unreadable; a leading byte-order
/// mark is dropped.
pub(crate) fn read_text(path: &Path) -> Result<String, IoError> {
    let bytes = read_bytes(path)?;
    let text = match String::from_utf8(bytes) {
        Ok(text) => text,
        Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
    };
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_owned(),
        None => text,
    })
}

/// The lines of `text` with their 1-based numbers. Lines end at `\n`; any `\r` before it is
/// dropped, so LF, CRLF and the `\r\r\n` of some PhotoModeler tables all read alike. A final
/// empty line after the last `\n` is not reported.
pub(crate) fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let body = text.strip_suffix('\n').unwrap_or(text);
    let empty = text.is_empty();
    body.split('\n')
        .filter(move |_| !empty)
        .map(|line| line.trim_end_matches('\r'))
        .enumerate()
        .map(|(i, line)| (i + 1, line))
}

/// Whether a line is blank or a `#` comment (first non-blank character `#`).
pub(crate) fn is_blank_or_comment(line: &str) -> bool {
    let t = line.trim();
    t.is_empty() || t.starts_with('#')
}

/// Splits a DBAT table record: at commas if the line has one (fields trimmed; a field may then
/// contain blanks, e.g. a path), otherwise at runs of whitespace.
pub(crate) fn split_record(line: &str) -> Vec<&str> {
    let line = line.trim();
    if line.contains(',') {
        line.split(',').map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// Splits one line of a comma-separated table with `"`-quoted fields (a quoted field may
/// contain commas; `""` inside quotes is one `"`). Fields are trimmed. Returns `Err` with a
/// message for an unterminated quote.
pub(crate) fn split_quoted_csv(line: &str) -> Result<Vec<String>, String> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut chars = line.chars().peekable();
    let mut in_quotes = false;
    let mut was_quoted = false;
    while let Some(c) = chars.next() {
        if in_quotes {
            if c == '"' {
                if chars.peek() == Some(&'"') {
                    field.push('"');
                    chars.next();
                } else {
                    in_quotes = false;
                }
            } else {
                field.push(c);
            }
        } else if c == '"' && field.trim().is_empty() && !was_quoted {
            field.clear();
            in_quotes = true;
            was_quoted = true;
        } else if c == ',' {
            fields.push(finish_field(&field));
            field.clear();
            was_quoted = false;
        } else {
            field.push(c);
        }
    }
    if in_quotes {
        return Err("unterminated `\"` quote".to_owned());
    }
    fields.push(finish_field(&field));
    Ok(fields)
}

fn finish_field(field: &str) -> String {
    // Quoted or not, the field is trimmed (text after a closing quote, normally only blanks,
    // is kept).
    field.trim().to_owned()
}

/// A token as shown in a message: control characters escaped, at most 40 characters.
pub(crate) fn show(text: &str) -> String {
    const MAX_CHARS: usize = 40;
    let mut shown = String::new();
    for (n, c) in text.chars().enumerate() {
        if n == MAX_CHARS {
            shown.push('…');
            break;
        }
        if c.is_control() {
            shown.extend(c.escape_debug());
        } else {
            shown.push(c);
        }
    }
    shown
}

/// An [`IoError::Parse`].
pub(crate) fn parse_error(
    file: &str,
    line: usize,
    field: impl Into<String>,
    message: impl Into<String>,
) -> IoError {
    IoError::Parse {
        file: file.to_owned(),
        line,
        field: field.into(),
        message: message.into(),
    }
}

/// A finite floating-point number.
pub(crate) fn number(file: &str, line: usize, field: &str, token: &str) -> Result<f64, IoError> {
    match token.trim().parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value),
        Ok(_) => Err(parse_error(
            file,
            line,
            field,
            format!("not a finite number: `{}`", show(token)),
        )),
        Err(_) => Err(parse_error(
            file,
            line,
            field,
            format!("expected a number, found `{}`", show(token)),
        )),
    }
}

/// A finite number that must be > 0 (a standard deviation).
pub(crate) fn positive(file: &str, line: usize, field: &str, token: &str) -> Result<f64, IoError> {
    let value = number(file, line, field, token)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(parse_error(
            file,
            line,
            field,
            format!("must be > 0, found `{}`", show(token)),
        ))
    }
}

/// A non-negative decimal integer (an id, a count, an image number).
pub(crate) fn unsigned(file: &str, line: usize, field: &str, token: &str) -> Result<u64, IoError> {
    let t = token.trim();
    match t.parse::<u64>() {
        Ok(value) => Ok(value),
        Err(e) if *e.kind() == std::num::IntErrorKind::PosOverflow => Err(parse_error(
            file,
            line,
            field,
            format!("integer `{}` is too large", show(t)),
        )),
        Err(_) => Err(parse_error(
            file,
            line,
            field,
            format!("expected a non-negative integer, found `{}`", show(t)),
        )),
    }
}

/// The bytes of a file; a missing or unreadable file is [`IoError::Open`], a failing read
/// [`IoError::Read`].
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|source| {
        if matches!(
            source.kind(),
            std::io::ErrorKind::NotFound | std::io::ErrorKind::PermissionDenied
        ) {
            IoError::Open {
                path: path.to_path_buf(),
                source,
            }
        } else {
            IoError::Read {
                path: path.to_path_buf(),
                source,
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_numbered_and_stripped_of_carriage_returns() {
        let text = "a\r\nb\r\r\n\nc";
        let lines: Vec<_> = numbered_lines(text).collect();
        assert_eq!(lines, [(1, "a"), (2, "b"), (3, ""), (4, "c")]);
        assert_eq!(numbered_lines("x\n").count(), 1);
        assert_eq!(numbered_lines("").count(), 0);
    }

    #[test]
    fn records_split_at_commas_or_whitespace() {
        assert_eq!(split_record(" 1, CP 1 ,0,1 "), ["1", "CP 1", "0", "1"]);
        assert_eq!(split_record("1\t2   3"), ["1", "2", "3"]);
    }

    #[test]
    fn quoted_csv_fields_keep_their_commas() {
        assert_eq!(
            split_quoted_csv(r#"2," ","1,2,3",0.5, ,"a""b""#).unwrap(),
            ["2", "", "1,2,3", "0.5", "", "a\"b"]
        );
        assert!(split_quoted_csv(r#"1,"open"#).is_err());
    }

    #[test]
    fn numbers_are_finite_and_integers_non_negative() {
        assert_eq!(number("f", 1, "x", " 1e3 ").unwrap(), 1000.0);
        let e = number("f", 7, "x", "abc").unwrap_err().to_string();
        assert_eq!(e, "f:7: field `x`: expected a number, found `abc`");
        assert!(number("f", 1, "x", "NaN").is_err());
        assert!(unsigned("f", 1, "id", "-1").is_err());
        let e = positive("f", 3, "sxy", "0").unwrap_err().to_string();
        assert_eq!(e, "f:3: field `sxy`: must be > 0, found `0`");
    }
}
