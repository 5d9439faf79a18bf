//! The `format` and `units` attributes of a table: DBAT's column names per table kind, which
//! values each column sets (to reject `sx,sxy`), the parsed [`TableFormat`], and the unit of
//! prior-EO angles ([`AngleUnit`]); see "Tables" in the module docs of [`crate::dbat`].

use crate::text::show;

/// The `units` attribute of a prior-EO file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AngleUnit {
    Radian,
    Degrees,
    Gon,
}

/// Which columns a table kind knows, by format name.
pub(super) type ColumnSet = &'static [(&'static str, Col)];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Col {
    Id,
    Im,
    Label,
    Path,
    Skip,
    X,
    Y,
    Z,
    Sx,
    Sy,
    Sz,
    Sxy,
    Sxyz,
    Omega,
    Phi,
    Kappa,
    So,
    Sp,
    Sk,
    Sang,
}

pub(super) const OBJECT_COLUMNS: ColumnSet = &[
    ("id", Col::Id),
    ("label", Col::Label),
    ("dummy", Col::Skip),
    ("ignored", Col::Skip),
    ("x", Col::X),
    ("y", Col::Y),
    ("z", Col::Z),
    ("sx", Col::Sx),
    ("sy", Col::Sy),
    ("sz", Col::Sz),
    ("sxy", Col::Sxy),
    ("sxyz", Col::Sxyz),
];

pub(super) const IMAGE_COLUMNS: ColumnSet = &[
    ("id", Col::Id),
    ("label", Col::Label),
    ("path", Col::Path),
    ("dummy", Col::Skip),
    ("ignored", Col::Skip),
];

pub(super) const IMAGE_POINT_COLUMNS: ColumnSet = &[
    ("id", Col::Id),
    ("im", Col::Im),
    ("ignored", Col::Skip),
    ("dummy", Col::Skip),
    ("x", Col::X),
    ("y", Col::Y),
    ("sx", Col::Sx),
    ("sy", Col::Sy),
    ("sxy", Col::Sxy),
];

pub(super) const EO_COLUMNS: ColumnSet = &[
    ("id", Col::Id),
    ("label", Col::Label),
    ("ignored", Col::Skip),
    ("dummy", Col::Skip),
    ("x", Col::X),
    ("y", Col::Y),
    ("z", Col::Z),
    ("sx", Col::Sx),
    ("sy", Col::Sy),
    ("sz", Col::Sz),
    ("sxy", Col::Sxy),
    ("sxyz", Col::Sxyz),
    ("omega", Col::Omega),
    ("phi", Col::Phi),
    ("kappa", Col::Kappa),
    ("so", Col::So),
    ("sp", Col::Sp),
    ("sk", Col::Sk),
    ("sang", Col::Sang),
];

/// The values a column sets, as bit flags (to reject `sx,sxy`).
pub(super) fn col_targets(col: Col) -> u32 {
    const ID: u32 = 1;
    const IM: u32 = 1 << 1;
    const LABEL: u32 = 1 << 2;
    const PATH: u32 = 1 << 3;
    const X: u32 = 1 << 4;
    const Y: u32 = 1 << 5;
    const Z: u32 = 1 << 6;
    const SX: u32 = 1 << 7;
    const SY: u32 = 1 << 8;
    const SZ: u32 = 1 << 9;
    const O: u32 = 1 << 10;
    const P: u32 = 1 << 11;
    const K: u32 = 1 << 12;
    const SO: u32 = 1 << 13;
    const SP: u32 = 1 << 14;
    const SK: u32 = 1 << 15;
    match col {
        Col::Id => ID,
        Col::Im => IM,
        Col::Label => LABEL,
        Col::Path => PATH,
        Col::Skip => 0,
        Col::X => X,
        Col::Y => Y,
        Col::Z => Z,
        Col::Sx => SX,
        Col::Sy => SY,
        Col::Sz => SZ,
        Col::Sxy => SX | SY,
        Col::Sxyz => SX | SY | SZ,
        Col::Omega => O,
        Col::Phi => P,
        Col::Kappa => K,
        Col::So => SO,
        Col::Sp => SP,
        Col::Sk => SK,
        Col::Sang => SO | SP | SK,
    }
}

/// A parsed `format` attribute: the columns and their names as written.
#[derive(Debug, Clone)]
pub(super) struct TableFormat {
    pub(super) cols: Vec<Col>,
    pub(super) names: Vec<String>,
    pub(super) text: String,
}

impl TableFormat {
    pub(super) fn has(&self, col: Col) -> bool {
        self.cols.contains(&col)
    }
}

/// Parses a `format` string against the known columns; `required` are names that must be
/// present. Errors are one-line messages.
pub(super) fn table_format(
    format: &str,
    known: ColumnSet,
    required: &[&str],
) -> Result<TableFormat, String> {
    let names: Vec<String> = format
        .split(',')
        .map(|part| part.split_whitespace().collect::<String>())
        .collect();
    if names.iter().all(String::is_empty) {
        return Err("the format is empty".to_owned());
    }
    let mut unknown = Vec::new();
    let mut cols = Vec::new();
    for name in &names {
        match known.iter().find(|(n, _)| n == name) {
            Some(&(_, col)) => cols.push(col),
            None => unknown.push(format!("`{}`", show(name))),
        }
    }
    if !unknown.is_empty() {
        let known_names: Vec<&str> = known.iter().map(|(n, _)| *n).collect();
        return Err(format!(
            "unknown column{} {} in format `{}` (known: {})",
            if unknown.len() > 1 { "s" } else { "" },
            unknown.join(", "),
            show(format),
            known_names.join(", ")
        ));
    }
    let mut set = 0u32;
    for (col, name) in cols.iter().zip(&names) {
        let targets = col_targets(*col);
        if set & targets != 0 {
            return Err(format!(
                "column `{name}` sets a value that an earlier column of format `{}` already sets",
                show(format)
            ));
        }
        set |= targets;
    }
    let missing: Vec<String> = required
        .iter()
        .filter(|r| !names.iter().any(|n| n == *r))
        .map(|r| format!("`{r}`"))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "format `{}` lacks the required column{} {}",
            show(format),
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", ")
        ));
    }
    Ok(TableFormat {
        cols,
        names,
        text: format.trim().to_owned(),
    })
}

pub(super) fn eo_format(
    format: &str,
    angle_unit: Option<AngleUnit>,
) -> Result<TableFormat, String> {
    let f = table_format(format, EO_COLUMNS, &[])?;
    if !f.has(Col::Id) && !f.has(Col::Label) {
        return Err(format!(
            "format `{}` needs an `id` or a `label` column",
            show(format)
        ));
    }
    let groups: [(&str, [Col; 3]); 2] = [
        ("x, y, z", [Col::X, Col::Y, Col::Z]),
        ("omega, phi, kappa", [Col::Omega, Col::Phi, Col::Kappa]),
    ];
    for (names, group) in groups {
        let present = group.iter().filter(|c| f.has(**c)).count();
        if present != 0 && present != 3 {
            return Err(format!(
                "format `{}` has only some of {names}: give all three or none",
                show(format)
            ));
        }
    }
    if f.has(Col::Omega) && angle_unit.is_none() {
        return Err(format!(
            "format `{}` has angles but no angle unit is given (`units` = radian, degrees or gon)",
            show(format)
        ));
    }
    Ok(f)
}

/// The σ a column sets: (first coordinate, count).
pub(super) fn sigma_span(col: Col) -> Option<(usize, usize)> {
    match col {
        Col::Sx | Col::So => Some((0, 1)),
        Col::Sy | Col::Sp => Some((1, 1)),
        Col::Sz | Col::Sk => Some((2, 1)),
        Col::Sxy => Some((0, 2)),
        Col::Sxyz | Col::Sang => Some((0, 3)),
        _ => None,
    }
}
