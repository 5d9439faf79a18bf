//! BAL ("Bundle Adjustment in the Large", Agarwal, Snavely, Seitz, Szeliski 2010,
//! <https://grail.cs.washington.edu/projects/bal/>) problem files.
//!
//! A BAL file is a sequence of whitespace-separated values:
//!
//! ```text
//! num_cameras num_points num_observations
//! camera_index point_index x y          (num_observations times)
//! φx φy φz tx ty tz f k1 k2             (num_cameras times, usually one value per line)
//! X Y Z                                 (num_points times, usually one value per line)
//! ```
//!
//! The reader does not depend on the line layout: it splits the file into tokens at ASCII
//! whitespace (space, tab, CR, LF, VT, FF) and keeps the 1-based line number of each token for
//! its messages. Counts and indices must be non-negative decimal integers, every other value a
//! finite floating-point number; indices must be below the counts; nothing may follow the last
//! point value. The camera and point model is [`orient_ba::models::bal`].
//!
//! Errors are [`IoError::Parse`] naming file, line and field, for example
//!
//! ```text
//! problem-49-7776-pre.txt:7: field `observation[5].camera_index`: camera index 49 out of range 0..49
//! problem-49-7776-pre.txt:31848: field `camera[0].t_x`: expected a number, found `abc`
//! problem-49-7776-pre.txt:55613: field `point[7775].z`: unexpected end of file, expected a number (the header implies 151144 values, the file has 151143)
//! ```
//!
//! Counts from the header are trusted for allocation only once the file is known to contain
//! that many tokens, so a hostile header cannot make the reader allocate more than the file's
//! own size.
//!
//! [`write_bal`] writes the same layout as the published files (header, one observation per
//! line, then one value per line) with 17 significant digits (`{:.16e}`), which reads back
//! bit-exactly.

use std::fmt::{self, Write as _};
use std::io::Read as _;
use std::num::IntErrorKind;
use std::path::Path;

use orient_ba::models::bal::{BalObservation, BalProblem};

use crate::IoError;

/// Names of the nine camera parameters, in file order, as used in field names
/// (`camera[3].f`).
pub const CAMERA_PARAMETER_NAMES: [&str; 9] = [
    "phi_x", "phi_y", "phi_z", "t_x", "t_y", "t_z", "f", "k1", "k2",
];

/// Names of the three point coordinates, in file order (`point[17].z`).
pub const POINT_COORDINATE_NAMES: [&str; 3] = ["x", "y", "z"];

/// Reads a BAL file. Errors name `path`, the line and the field.
pub fn read_bal(path: &Path) -> Result<BalProblem, IoError> {
    let mut file = std::fs::File::open(path).map_err(|source| IoError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes)
        .map_err(|source| IoError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    // The bytes are tokenised directly: a token that is not UTF-8 is reported like any other
    // malformed value, with its line and field.
    parse_bytes(&bytes, &path.display().to_string())
}

/// Parses the text of a BAL file; `source` is the name used in error messages (usually the
/// file's path).
pub fn parse_bal(text: &str, source: &str) -> Result<BalProblem, IoError> {
    parse_bytes(text.as_bytes(), source)
}

/// Writes `problem` to `path` as a BAL file, atomically (a temporary file in the same directory,
/// renamed over `path`; on failure `path` is unchanged). Values are written with 17 significant
/// digits and read back bit-exactly by [`read_bal`].
///
/// A problem that would not read back (an index out of range, a NaN or infinite value) is
/// rejected with [`IoError::Invalid`] before anything is written.
pub fn write_bal(path: &Path, problem: &BalProblem) -> Result<(), IoError> {
    validate(problem, &path.display().to_string())?;
    crate::write_atomically(path, format_bal(problem).as_bytes())
}

// ---------------------------------------------------------------------------------------------
// Field names

/// The value a token stands for; formatted only when an error is reported.
#[derive(Debug, Clone, Copy)]
enum Field {
    NumCameras,
    NumPoints,
    NumObservations,
    ObservationCamera(usize),
    ObservationPoint(usize),
    ObservationX(usize),
    ObservationY(usize),
    Camera(usize, usize),
    Point(usize, usize),
    EndOfFile,
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Field::NumCameras => f.write_str("num_cameras"),
            Field::NumPoints => f.write_str("num_points"),
            Field::NumObservations => f.write_str("num_observations"),
            Field::ObservationCamera(i) => write!(f, "observation[{i}].camera_index"),
            Field::ObservationPoint(i) => write!(f, "observation[{i}].point_index"),
            Field::ObservationX(i) => write!(f, "observation[{i}].x"),
            Field::ObservationY(i) => write!(f, "observation[{i}].y"),
            Field::Camera(j, k) => write!(f, "camera[{j}].{}", CAMERA_PARAMETER_NAMES[k]),
            Field::Point(i, c) => write!(f, "point[{i}].{}", POINT_COORDINATE_NAMES[c]),
            Field::EndOfFile => f.write_str("end of file"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Tokeniser

/// Whitespace as C's `isspace` in the "C" locale (what BAL's own `fscanf` readers accept).
#[inline]
fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c)
}

/// Number of whitespace-separated tokens in `bytes`.
fn count_tokens(bytes: &[u8]) -> usize {
    let mut count = 0;
    let mut in_token = false;
    for &b in bytes {
        let space = is_space(b);
        count += usize::from(in_token && space);
        in_token = !space;
    }
    count + usize::from(in_token)
}

#[derive(Debug, Clone, Copy)]
struct Token<'a> {
    text: &'a [u8],
    /// 1-based line of the token.
    line: usize,
}

struct Tokens<'a> {
    bytes: &'a [u8],
    pos: usize,
    /// 1-based line at `pos`; once the tokens are exhausted, the line where the file ends.
    line: usize,
}

impl<'a> Tokens<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            pos: 0,
            line: 1,
        }
    }

    #[inline]
    fn next_token(&mut self) -> Option<Token<'a>> {
        let bytes = self.bytes;
        let mut pos = self.pos;
        while pos < bytes.len() && is_space(bytes[pos]) {
            self.line += usize::from(bytes[pos] == b'\n');
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !is_space(bytes[pos]) {
            pos += 1;
        }
        self.pos = pos;
        (pos > start).then(|| Token {
            text: &bytes[start..pos],
            line: self.line,
        })
    }
}

/// A token as shown in a message: lossy UTF-8, control characters escaped, at most 40
/// characters, so that the message stays one readable line.
fn show(text: &[u8]) -> String {
    const MAX_CHARS: usize = 40;
    let lossy = String::from_utf8_lossy(text);
    let mut shown = String::new();
    for (n, c) in lossy.chars().enumerate() {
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

// ---------------------------------------------------------------------------------------------
// Parser

const INTEGER: &str = "a non-negative integer";
const NUMBER: &str = "a number";

struct Parser<'a> {
    tokens: Tokens<'a>,
    file: &'a str,
    /// Tokens in the whole file.
    available: usize,
    /// Tokens the header implies (header included); `None` before the header is read or if
    /// the count overflows.
    needed: Option<usize>,
    header_read: bool,
}

impl<'a> Parser<'a> {
    fn error(&self, line: usize, field: Field, message: String) -> IoError {
        IoError::Parse {
            file: self.file.to_owned(),
            line,
            field: field.to_string(),
            message,
        }
    }

    /// The header's implied size against the file's, for end-of-file and trailing messages.
    fn size_note(&self) -> String {
        match self.needed {
            Some(needed) => format!(
                " (the header implies {needed} values, the file has {})",
                self.available
            ),
            None if self.header_read => format!(
                " (the header implies more values than can be counted, the file has {})",
                self.available
            ),
            None => String::new(),
        }
    }

    #[inline]
    fn next(&mut self, field: Field, expected: &str) -> Result<Token<'a>, IoError> {
        match self.tokens.next_token() {
            Some(token) => Ok(token),
            None => Err(self.error(
                self.tokens.line,
                field,
                format!(
                    "unexpected end of file, expected {expected}{}",
                    self.size_note()
                ),
            )),
        }
    }

    /// A non-negative integer (count or index) and its line.
    #[inline]
    fn integer(&mut self, field: Field) -> Result<(usize, usize), IoError> {
        let token = self.next(field, INTEGER)?;
        let parsed = std::str::from_utf8(token.text)
            .ok()
            .map(str::parse::<usize>);
        match parsed {
            Some(Ok(value)) => Ok((value, token.line)),
            Some(Err(e)) if *e.kind() == IntErrorKind::PosOverflow => Err(self.error(
                token.line,
                field,
                format!("integer `{}` is too large", show(token.text)),
            )),
            _ => Err(self.error(
                token.line,
                field,
                format!("expected {INTEGER}, found `{}`", show(token.text)),
            )),
        }
    }

    /// An index below `bound`; `what` is "camera" or "point".
    #[inline]
    fn index(&mut self, field: Field, bound: usize, what: &str) -> Result<usize, IoError> {
        let (value, line) = self.integer(field)?;
        if value < bound {
            Ok(value)
        } else {
            Err(self.error(
                line,
                field,
                format!("{what} index {value} out of range 0..{bound}"),
            ))
        }
    }

    /// A finite floating-point number.
    #[inline]
    fn number(&mut self, field: Field) -> Result<f64, IoError> {
        let token = self.next(field, NUMBER)?;
        let parsed = std::str::from_utf8(token.text)
            .ok()
            .and_then(|s| s.parse::<f64>().ok());
        match parsed {
            Some(value) if value.is_finite() => Ok(value),
            Some(_) => Err(self.error(
                token.line,
                field,
                format!("not a finite number: `{}`", show(token.text)),
            )),
            None => Err(self.error(
                token.line,
                field,
                format!("expected {NUMBER}, found `{}`", show(token.text)),
            )),
        }
    }
}

/// Tokens a file with these counts has, header included; `None` on overflow.
fn needed_tokens(num_cameras: usize, num_points: usize, num_observations: usize) -> Option<usize> {
    let observations = num_observations.checked_mul(4)?;
    let cameras = num_cameras.checked_mul(9)?;
    let points = num_points.checked_mul(3)?;
    3usize
        .checked_add(observations)?
        .checked_add(cameras)?
        .checked_add(points)
}

fn parse_bytes(bytes: &[u8], file: &str) -> Result<BalProblem, IoError> {
    let mut p = Parser {
        tokens: Tokens::new(bytes),
        file,
        available: count_tokens(bytes),
        needed: None,
        header_read: false,
    };

    let (num_cameras, cameras_line) = p.integer(Field::NumCameras)?;
    let (num_points, points_line) = p.integer(Field::NumPoints)?;
    let (num_observations, _) = p.integer(Field::NumObservations)?;
    p.needed = needed_tokens(num_cameras, num_points, num_observations);
    p.header_read = true;
    if num_observations > 0 && num_cameras == 0 {
        return Err(p.error(
            cameras_line,
            Field::NumCameras,
            format!(
                "is 0 but num_observations is {num_observations}: every observation needs a camera"
            ),
        ));
    }
    if num_observations > 0 && num_points == 0 {
        return Err(p.error(
            points_line,
            Field::NumPoints,
            format!(
                "is 0 but num_observations is {num_observations}: every observation needs a point"
            ),
        ));
    }

    let mut problem = BalProblem::default();
    // Reserve only what the file can actually hold. If the header claims more, nothing is
    // reserved and the loops below stop with an error at the first missing (or earlier
    // malformed) token, so memory stays bounded by the file's size.
    if p.needed.is_some_and(|needed| needed <= p.available) {
        problem.observations.reserve_exact(num_observations);
        problem.cameras.reserve_exact(num_cameras);
        problem.points.reserve_exact(num_points);
    }

    for i in 0..num_observations {
        let camera = p.index(Field::ObservationCamera(i), num_cameras, "camera")?;
        let point = p.index(Field::ObservationPoint(i), num_points, "point")?;
        let x = p.number(Field::ObservationX(i))?;
        let y = p.number(Field::ObservationY(i))?;
        problem.observations.push(BalObservation {
            camera,
            point,
            x,
            y,
        });
    }
    for j in 0..num_cameras {
        let mut camera = [0.0; 9];
        for (k, value) in camera.iter_mut().enumerate() {
            *value = p.number(Field::Camera(j, k))?;
        }
        problem.cameras.push(camera);
    }
    for i in 0..num_points {
        let mut point = [0.0; 3];
        for (c, value) in point.iter_mut().enumerate() {
            *value = p.number(Field::Point(i, c))?;
        }
        problem.points.push(point);
    }

    if let Some(token) = p.tokens.next_token() {
        let needed = p.needed.unwrap_or(usize::MAX);
        return Err(p.error(
            token.line,
            Field::EndOfFile,
            format!(
                "expected end of file after the {needed} values the header implies, found `{}` \
                 (the file has {} values)",
                show(token.text),
                p.available
            ),
        ));
    }
    Ok(problem)
}

// ---------------------------------------------------------------------------------------------
// Writer

/// Checks that `problem` would read back: indices in range, every value finite.
fn validate(problem: &BalProblem, file: &str) -> Result<(), IoError> {
    let invalid = |field: Field, message: String| IoError::Invalid {
        file: file.to_owned(),
        field: field.to_string(),
        message,
    };
    let not_finite =
        |field: Field, value: f64| invalid(field, format!("not a finite number: `{value}`"));
    let (num_cameras, num_points) = (problem.cameras.len(), problem.points.len());
    for (i, o) in problem.observations.iter().enumerate() {
        if o.camera >= num_cameras {
            let message = format!("camera index {} out of range 0..{num_cameras}", o.camera);
            return Err(invalid(Field::ObservationCamera(i), message));
        }
        if o.point >= num_points {
            let message = format!("point index {} out of range 0..{num_points}", o.point);
            return Err(invalid(Field::ObservationPoint(i), message));
        }
        if !o.x.is_finite() {
            return Err(not_finite(Field::ObservationX(i), o.x));
        }
        if !o.y.is_finite() {
            return Err(not_finite(Field::ObservationY(i), o.y));
        }
    }
    for (j, camera) in problem.cameras.iter().enumerate() {
        if let Some(k) = camera.iter().position(|v| !v.is_finite()) {
            return Err(not_finite(Field::Camera(j, k), camera[k]));
        }
    }
    for (i, point) in problem.points.iter().enumerate() {
        if let Some(c) = point.iter().position(|v| !v.is_finite()) {
            return Err(not_finite(Field::Point(i, c), point[c]));
        }
    }
    Ok(())
}

/// The text of a BAL file: header, one observation per line, then one value per line, every
/// floating-point value with 17 significant digits.
fn format_bal(problem: &BalProblem) -> String {
    let values =
        4 * problem.observations.len() + 9 * problem.cameras.len() + 3 * problem.points.len();
    let mut text = String::with_capacity(32 + 25 * values);
    // Writing to a String cannot fail: the fmt::Results below are always Ok.
    let _ = writeln!(
        text,
        "{} {} {}",
        problem.cameras.len(),
        problem.points.len(),
        problem.observations.len()
    );
    for o in &problem.observations {
        let _ = writeln!(text, "{} {} {:.16e} {:.16e}", o.camera, o.point, o.x, o.y);
    }
    for value in problem
        .cameras
        .iter()
        .flatten()
        .chain(problem.points.iter().flatten())
    {
        let _ = writeln!(text, "{value:.16e}");
    }
    text
}

// ---------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A small problem with awkward values: 2 cameras, 3 points, 4 observations.
    fn small_problem() -> BalProblem {
        BalProblem {
            cameras: vec![
                [0.01, -0.02, 0.03, 1.5, -2.25, 3.125, 500.0, -1e-7, 2.5e-13],
                [
                    -0.0,
                    0.0,
                    f64::MIN_POSITIVE,
                    0.1 + 0.2,
                    std::f64::consts::PI,
                    -1e300,
                    1e-310,
                    7.0,
                    -8.0,
                ],
            ],
            points: vec![
                [1.0, 2.0, -3.0],
                [0.1, -0.2, 1e-5],
                [f64::MAX, f64::MIN, 5e-324],
            ],
            observations: vec![
                BalObservation {
                    camera: 0,
                    point: 0,
                    x: -332.65,
                    y: 262.09,
                },
                BalObservation {
                    camera: 1,
                    point: 0,
                    x: -199.76,
                    y: 166.7,
                },
                BalObservation {
                    camera: 1,
                    point: 1,
                    x: 0.0,
                    y: -0.0,
                },
                BalObservation {
                    camera: 0,
                    point: 2,
                    x: 1e3,
                    y: 2.5,
                },
            ],
        }
    }

    /// The file text of `problem` as lines (line `n` is `lines[n - 1]`).
    fn lines_of(problem: &BalProblem) -> Vec<String> {
        format_bal(problem).lines().map(str::to_owned).collect()
    }

    /// Parses `lines` joined with '\n' (and a final newline) and returns the error.
    fn parse_error(lines: &[String]) -> IoError {
        let text = lines.join("\n") + "\n";
        parse_bal(&text, "test.bal").expect_err("the text must not parse")
    }

    /// Asserts an `IoError::Parse` with this line, field and message.
    fn assert_parse_error(error: &IoError, line: usize, field: &str, message: &str) {
        match error {
            IoError::Parse {
                file,
                line: l,
                field: f,
                message: m,
            } => {
                assert_eq!(file, "test.bal", "{error}");
                assert_eq!(
                    (*l, f.as_str(), m.as_str()),
                    (line, field, message),
                    "{error}"
                );
            }
            other => panic!("expected IoError::Parse, got {other:?}"),
        }
        let shown = error.to_string();
        assert_eq!(
            shown,
            format!("test.bal:{line}: field `{field}`: {message}")
        );
        assert!(!shown.contains('\n'), "one line: {shown:?}");
    }

    /// Line of `camera[j][k]` / `point[i][c]` in the layout `format_bal` writes.
    fn camera_line(p: &BalProblem, j: usize, k: usize) -> usize {
        2 + p.observations.len() + 9 * j + k
    }
    fn point_line(p: &BalProblem, i: usize, c: usize) -> usize {
        2 + p.observations.len() + 9 * p.cameras.len() + 3 * i + c
    }

    fn assert_bit_equal(a: &BalProblem, b: &BalProblem) {
        let bits = |p: &BalProblem| {
            let obs: Vec<_> = p
                .observations
                .iter()
                .map(|o| (o.camera, o.point, o.x.to_bits(), o.y.to_bits()))
                .collect();
            let cams: Vec<_> = p.cameras.iter().flatten().map(|v| v.to_bits()).collect();
            let pts: Vec<_> = p.points.iter().flatten().map(|v| v.to_bits()).collect();
            (obs, cams, pts)
        };
        assert_eq!(bits(a), bits(b));
    }

    /// A fresh, empty directory under the system temporary directory.
    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("orient-io-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn parses_a_small_file_exactly_in_any_layout() {
        let text = "2 3 4\r\n\
                    0 0 -3.326500e+02 2.620900e+02\r\n\
                    1 0\t-1.9976e2   166.7\n\
                    1 1 0 -0\n  0 2 1e3 2.5\n\
                    0.01 -0.02 0.03 1.5 -2.25 3.125 500 -1e-7 2.5e-13\n\
                    -0.0\n0.0\n2.2250738585072014e-308\n0.30000000000000004\n3.141592653589793\n\
                    -1e300 1e-310 +7 -8.\n\
                    1 2 -3\x0c0.1 -0.2 1e-5\n\
                    1.7976931348623157e308 -1.7976931348623157e308 5e-324";
        let problem = parse_bal(text, "small.bal").unwrap();
        assert_bit_equal(&problem, &small_problem());
        assert_eq!(problem, small_problem());
    }

    #[test]
    fn empty_problem_is_valid() {
        let problem = parse_bal("0 0 0\n", "empty.bal").unwrap();
        assert_eq!(problem, BalProblem::default());
        // Cameras and points without observations are valid too.
        let problem = parse_bal("1 1 0 1 2 3 4 5 6 7 8 9 10 11 12", "x").unwrap();
        assert_eq!((problem.cameras.len(), problem.points.len()), (1, 1));
        assert_eq!(problem.points[0], [10.0, 11.0, 12.0]);
    }

    #[test]
    fn truncated_file_names_the_missing_field_and_the_end_line() {
        let p = small_problem();
        let lines = lines_of(&p);
        let n = lines.len(); // 1 + 4 + 18 + 9 = 32 lines
        assert_eq!(n, 32);

        // Last point value missing; the text ends with a newline → line n (= last line + 1).
        let e = parse_error(&lines[..n - 1]);
        assert_parse_error(
            &e,
            n,
            "point[2].z",
            "unexpected end of file, expected a number (the header implies 46 values, the file has 45)",
        );
        // Without the final newline the end is on the last line.
        let text = lines[..n - 1].join("\n");
        match parse_bal(&text, "test.bal").unwrap_err() {
            IoError::Parse { line, field, .. } => {
                assert_eq!((line, field.as_str()), (n - 1, "point[2].z"))
            }
            other => panic!("{other:?}"),
        }

        // Cut inside the cameras and inside an observation line.
        let e = parse_error(&lines[..camera_line(&p, 1, 6) - 1]);
        assert_parse_error(
            &e,
            camera_line(&p, 1, 6),
            "camera[1].f",
            "unexpected end of file, expected a number (the header implies 46 values, the file has 34)",
        );
        let e = parse_bal("2 3 4\n0 0 1 2\n1 0 3", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            3,
            "observation[1].y",
            "unexpected end of file, expected a number (the header implies 46 values, the file has 10)",
        );
        let e = parse_bal("2 3 4\n0 0 1 2\n1", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            3,
            "observation[1].point_index",
            "unexpected end of file, expected a non-negative integer (the header implies 46 values, the file has 8)",
        );

        // Truncated header, and an empty file.
        let e = parse_bal("49 7776\n", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            2,
            "num_observations",
            "unexpected end of file, expected a non-negative integer",
        );
        let e = parse_bal("", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            1,
            "num_cameras",
            "unexpected end of file, expected a non-negative integer",
        );
    }

    #[test]
    fn non_number_is_an_error() {
        let p = small_problem();
        let mut lines = lines_of(&p);
        let line = camera_line(&p, 1, 3);
        lines[line - 1] = "abc".to_owned();
        assert_parse_error(
            &parse_error(&lines),
            line,
            "camera[1].t_x",
            "expected a number, found `abc`",
        );

        let mut lines = lines_of(&p);
        lines[2] = "1 0 -1.99e2 1,5".to_owned();
        assert_parse_error(
            &parse_error(&lines),
            3,
            "observation[1].y",
            "expected a number, found `1,5`",
        );

        let mut lines = lines_of(&p);
        let line = point_line(&p, 1, 0);
        lines[line - 1] = "0x1p3".to_owned();
        assert_parse_error(
            &parse_error(&lines),
            line,
            "point[1].x",
            "expected a number, found `0x1p3`",
        );
    }

    #[test]
    fn odd_tokens_are_shown_on_one_short_line() {
        // Control characters are escaped, long tokens cut, invalid UTF-8 replaced.
        let e = parse_bal("1 1 1\n0 0 1\x01x 2", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            2,
            "observation[0].x",
            "expected a number, found `1\\u{1}x`",
        );
        let long = "9".repeat(30) + &"a".repeat(30);
        let e = parse_bal(&format!("1 1 1\n0 0 {long} 2"), "test.bal").unwrap_err();
        let shown = format!("{}{}…", "9".repeat(30), "a".repeat(10));
        assert_parse_error(
            &e,
            2,
            "observation[0].x",
            &format!("expected a number, found `{shown}`"),
        );
        let e = parse_bytes(b"1 1 1\n0 0 1\xff 2", "test.bal").unwrap_err();
        match &e {
            IoError::Parse {
                file,
                line,
                field,
                message,
            } => {
                assert_eq!(
                    (file.as_str(), *line, field.as_str()),
                    ("test.bal", 2, "observation[0].x")
                );
                assert_eq!(message, "expected a number, found `1\u{fffd}`");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn index_out_of_range_is_an_error() {
        // 49 cameras, the observation refers to camera 49.
        let mut p = BalProblem {
            cameras: vec![[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]; 49],
            points: vec![[0.0; 3]; 2],
            observations: vec![
                BalObservation {
                    camera: 48,
                    point: 1,
                    x: 1.0,
                    y: 2.0
                };
                3
            ],
        };
        let mut lines = lines_of(&p);
        lines[2] = "49 1 1.0 2.0".to_owned();
        assert_parse_error(
            &parse_error(&lines),
            3,
            "observation[1].camera_index",
            "camera index 49 out of range 0..49",
        );
        let mut lines = lines_of(&p);
        lines[3] = "0 2 1.0 2.0".to_owned();
        assert_parse_error(
            &parse_error(&lines),
            4,
            "observation[2].point_index",
            "point index 2 out of range 0..2",
        );

        // The writer refuses the same problem.
        p.observations[1].camera = 49;
        let e = validate(&p, "out.bal").unwrap_err();
        assert_eq!(
            e.to_string(),
            "out.bal: field `observation[1].camera_index`: camera index 49 out of range 0..49"
        );
    }

    #[test]
    fn nan_and_inf_are_errors() {
        let p = small_problem();
        for (token, shown) in [
            ("nan", "nan"),
            ("NaN", "NaN"),
            ("inf", "inf"),
            ("-infinity", "-infinity"),
            ("1e400", "1e400"),
        ] {
            let mut lines = lines_of(&p);
            let line = point_line(&p, 2, 1);
            lines[line - 1] = token.to_owned();
            assert_parse_error(
                &parse_error(&lines),
                line,
                "point[2].y",
                &format!("not a finite number: `{shown}`"),
            );
        }
        let mut lines = lines_of(&p);
        lines[1] = "0 0 NaN 1".to_owned();
        assert_parse_error(
            &parse_error(&lines),
            2,
            "observation[0].x",
            "not a finite number: `NaN`",
        );
        let mut lines = lines_of(&p);
        let line = camera_line(&p, 0, 8);
        lines[line - 1] = "-inf".to_owned();
        assert_parse_error(
            &parse_error(&lines),
            line,
            "camera[0].k2",
            "not a finite number: `-inf`",
        );

        let mut q = small_problem();
        q.cameras[1][6] = f64::NAN;
        let e = validate(&q, "out.bal").unwrap_err();
        assert_eq!(
            e.to_string(),
            "out.bal: field `camera[1].f`: not a finite number: `NaN`"
        );
        let mut q = small_problem();
        q.points[0][2] = f64::NEG_INFINITY;
        let e = validate(&q, "out.bal").unwrap_err();
        assert_eq!(
            e.to_string(),
            "out.bal: field `point[0].z`: not a finite number: `-inf`"
        );
    }

    #[test]
    fn negative_or_non_integer_counts_and_indices_are_errors() {
        let e = parse_bal("2 -3 4\n", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            1,
            "num_points",
            "expected a non-negative integer, found `-3`",
        );
        let e = parse_bal("2.0 3 4\n", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            1,
            "num_cameras",
            "expected a non-negative integer, found `2.0`",
        );
        let e = parse_bal("2\n3\n4e1\n", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            3,
            "num_observations",
            "expected a non-negative integer, found `4e1`",
        );
        let e = parse_bal("1 1 99999999999999999999999\n", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            1,
            "num_observations",
            "integer `99999999999999999999999` is too large",
        );

        let p = small_problem();
        let mut lines = lines_of(&p);
        lines[2] = "1.0 0 1 2".to_owned();
        assert_parse_error(
            &parse_error(&lines),
            3,
            "observation[1].camera_index",
            "expected a non-negative integer, found `1.0`",
        );
        let mut lines = lines_of(&p);
        lines[4] = "0 -1 1 2".to_owned();
        assert_parse_error(
            &parse_error(&lines),
            5,
            "observation[3].point_index",
            "expected a non-negative integer, found `-1`",
        );
    }

    #[test]
    fn trailing_garbage_is_an_error() {
        let p = small_problem();
        let mut lines = lines_of(&p);
        lines.push(String::new());
        lines.push("  garbage".to_owned());
        let n = lines.len();
        assert_parse_error(
            &parse_error(&lines),
            n,
            "end of file",
            "expected end of file after the 46 values the header implies, found `garbage` (the file has 47 values)",
        );
        // An extra number on the last line is just as wrong; trailing whitespace is fine.
        let mut lines = lines_of(&p);
        lines.last_mut().unwrap().push_str(" 0");
        let e = parse_error(&lines);
        assert!(
            matches!(&e, IoError::Parse { line: 32, field, .. } if field == "end of file"),
            "{e}"
        );
        let text = format_bal(&p) + "\n \t\r\n\n";
        assert_eq!(parse_bal(&text, "x").unwrap(), p);
    }

    #[test]
    fn observations_without_cameras_or_points_are_errors() {
        let e = parse_bal("0 1 1\n0 0 1 2\n1 2 3\n", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            1,
            "num_cameras",
            "is 0 but num_observations is 1: every observation needs a camera",
        );
        let e = parse_bal("1\n0\n2\n", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            2,
            "num_points",
            "is 0 but num_observations is 2: every observation needs a point",
        );
    }

    #[test]
    fn hostile_header_does_not_allocate() {
        // Counts that would need exabytes (or overflow the token count) stop at the end of the
        // small file instead of reserving memory.
        let e = parse_bal(
            "10000000000000000000 10000000000000000000 10000000000000000000\n0 0 1 2\n",
            "test.bal",
        )
        .unwrap_err();
        assert_parse_error(
            &e,
            3,
            "observation[1].camera_index",
            "unexpected end of file, expected a non-negative integer \
             (the header implies more values than can be counted, the file has 7)",
        );
        let e = parse_bal("3 1000000000000 0\n", "test.bal").unwrap_err();
        assert_parse_error(
            &e,
            2,
            "camera[0].phi_x",
            "unexpected end of file, expected a number (the header implies 3000000000030 values, the file has 3)",
        );
        let e = parse_bal(&format!("{} 1 0\n", usize::MAX), "test.bal").unwrap_err();
        assert!(
            matches!(&e, IoError::Parse { field, .. } if field == "camera[0].phi_x"),
            "{e}"
        );
    }

    #[test]
    fn write_read_round_trip_is_bit_exact() {
        let dir = temp_dir("round-trip");
        let path = dir.join("small.bal");
        let p = small_problem();
        write_bal(&path, &p).unwrap();
        let q = read_bal(&path).unwrap();
        assert_bit_equal(&p, &q);
        // The layout is the published one: header, observation lines, one value per line.
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("2 3 4\n0 0 -3.3264999999999998e2 2.6208999999999997e2\n"),
            "{text}"
        );
        assert_eq!(text.lines().count(), 32);
        // Overwriting works and leaves no temporary file behind.
        write_bal(&path, &BalProblem::default()).unwrap();
        assert_eq!(read_bal(&path).unwrap(), BalProblem::default());
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("small.bal")]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_leaves_the_target_unchanged() {
        let dir = temp_dir("failed-write");
        let path = dir.join("keep.bal");
        std::fs::write(&path, "0 0 0\n").unwrap();
        // An invalid problem is rejected before anything is written.
        let mut bad = small_problem();
        bad.observations[0].point = 3;
        let e = write_bal(&path, &bad).unwrap_err();
        assert!(matches!(e, IoError::Invalid { .. }), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "0 0 0\n");
        // The target is a directory: the rename fails and the temporary file is removed.
        let sub = dir.join("sub");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("x"), "").unwrap();
        let e = write_bal(&sub, &small_problem()).unwrap_err();
        assert!(
            matches!(&e, IoError::Write { path, .. } if *path == sub),
            "{e}"
        );
        let mut names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(
            names,
            vec![
                std::ffi::OsString::from("keep.bal"),
                std::ffi::OsString::from("sub")
            ]
        );
        // A missing directory.
        let missing = dir.join("no-such-dir").join("x.bal");
        let e = write_bal(&missing, &small_problem()).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("cannot write `{}`", missing.display())
        );
        assert!(
            std::error::Error::source(&e).is_some(),
            "the OS error is the source"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_file_is_an_open_error() {
        let path = Path::new("/nonexistent/orient/problem.bal");
        let e = read_bal(path).unwrap_err();
        assert!(
            matches!(&e, IoError::Open { path: p, .. } if p == path),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "cannot open `/nonexistent/orient/problem.bal`"
        );
        assert!(
            std::error::Error::source(&e).is_some(),
            "the OS error is the source"
        );
    }

    #[test]
    fn error_messages_name_the_file_given_to_read_bal() {
        let dir = temp_dir("file-name");
        let path = dir.join("bad.bal");
        std::fs::write(&path, "1 1 1\n0 0 1 x\n").unwrap();
        let e = read_bal(&path).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{}:2: field `observation[0].y`: expected a number, found `x`",
                path.display()
            )
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    // ---- real files in ../shared/data (DESIGN.md §5) ----

    /// `$ORIENT_SHARED_DATA/bal/<name>` or `$CARGO_MANIFEST_DIR/../../shared/data/bal/<name>`;
    /// `None` (after printing that the test skipped) if absent, unless
    /// `ORIENT_REQUIRE_SHARED_DATA=1`.
    fn shared_bal_file(name: &str) -> Option<PathBuf> {
        let data = std::env::var_os("ORIENT_SHARED_DATA")
            .map(PathBuf::from)
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
        let path = data.join("bal").join(name);
        if path.is_file() {
            return Some(path);
        }
        if std::env::var("ORIENT_REQUIRE_SHARED_DATA").is_ok_and(|v| v == "1") {
            panic!(
                "{} not found and ORIENT_REQUIRE_SHARED_DATA=1",
                path.display()
            );
        }
        println!("skipped: {} not found", path.display());
        None
    }

    fn parse_f64s<'a>(tokens: impl Iterator<Item = &'a str>) -> Vec<f64> {
        tokens.map(|t| t.parse::<f64>().unwrap()).collect()
    }

    #[test]
    fn reads_ladybug_problem_49() {
        let Some(path) = shared_bal_file("problem-49-7776-pre.txt") else {
            return;
        };
        let p = read_bal(&path).unwrap();
        assert_eq!(
            (p.cameras.len(), p.points.len(), p.observations.len()),
            (49, 7776, 31843)
        );

        // Against the file text, read independently (one value per line after the observations).
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0].split_whitespace().collect::<Vec<_>>(),
            ["49", "7776", "31843"]
        );
        let first: Vec<&str> = lines[1].split_whitespace().collect();
        let o = p.observations[0];
        assert_eq!(
            (o.camera.to_string(), o.point.to_string()),
            (first[0].to_owned(), first[1].to_owned())
        );
        assert_eq!(
            [o.x.to_bits(), o.y.to_bits()],
            [
                first[2].parse::<f64>().unwrap().to_bits(),
                first[3].parse::<f64>().unwrap().to_bits()
            ]
        );
        assert_eq!((o.x, o.y), (-3.326500e+02, 2.620900e+02));
        let camera0 = parse_f64s(lines[1 + 31843..1 + 31843 + 9].iter().copied());
        assert_eq!(p.cameras[0].to_vec(), camera0);
        let last_point = parse_f64s(text.split_whitespace().rev().take(3))
            .into_iter()
            .rev()
            .collect::<Vec<_>>();
        assert_eq!(p.points[7775].to_vec(), last_point);

        // Write → read on real data is bit-exact too.
        let dir = temp_dir("problem-49");
        let copy = dir.join("problem-49.bal");
        write_bal(&copy, &p).unwrap();
        assert_bit_equal(&read_bal(&copy).unwrap(), &p);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn reads_the_other_shared_bal_files() {
        for (name, counts) in [
            ("dubrovnik-3-7-pre.txt", (3, 7, 19)),
            (
                "bal-ladybug-problem-49-7776-pre-shrink-1800.txt",
                (49, 1800, 10863),
            ),
        ] {
            let Some(path) = shared_bal_file(name) else {
                continue;
            };
            let p = read_bal(&path).unwrap();
            assert_eq!(
                (p.cameras.len(), p.points.len(), p.observations.len()),
                counts,
                "{name}"
            );
            let text = std::fs::read_to_string(&path).unwrap();
            assert_eq!(
                count_tokens(text.as_bytes()),
                needed_tokens(counts.0, counts.1, counts.2).unwrap()
            );
        }
    }
}
