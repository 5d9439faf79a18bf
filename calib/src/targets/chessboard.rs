//! Chessboards: the inner corners of a `cols × rows` board (OpenCV's pattern size) found in a
//! grey image, refined to sub-pixel saddle points and numbered row by row.
//!
//! ## Pipeline ([`detect_chessboard`])
//!
//! 1. **Saddle response**: the image smoothed with a Gaussian of σ =
//!    [`ChessboardOptions::smoothing_px`]; at every pixel the Hessian `H` of the smoothed image
//!    (central differences) and the response `s = −det H`, positive at a saddle. An ideal
//!    X-corner of contrast `C` (DN) smoothed with σ has `s = (C / (π σ²))²` at its centre, so
//!    `C_est = π σ² √s` is the corner's contrast in DN; local maxima of `s` (7 × 7) with
//!    `C_est ≥ ` [`ChessboardOptions::min_contrast`] are candidates.
//! 2. **Saddle point** (Lucchese & Mitra 2002): a quadratic
//!    `f = a x² + b xy + c y² + d x + e y + g` fitted by least squares to the smoothed image in
//!    a `(2w + 1)²` window (w = [`ChessboardOptions::refine_radius_px`]) sampled bilinearly
//!    around the current estimate; its stationary point `[2a b; b 2c] p = −[d e]` moves the
//!    estimate, until the step is below 0.001 px (at convergence the window is centred on the
//!    corner, so a centrally symmetric corner gives no bias). A fit that is not a saddle (`4ac − b² ≥ 0`) or does not converge drops the
//!    candidate. σ of the corner: the fit's residual σ propagated to `p` (per axis, px).
//! 3. **X-corner test**: the smoothed image on a circle of radius 2w around the corner,
//!    thresholded at its mean, must change sign exactly 4 times, opposite samples must agree
//!    (a chessboard corner is centrally symmetric) and the bright and dark halves must differ
//!    by the contrast. Outer board corners (one dark quadrant) and texture fail here.
//! 4. **Grid growth**: from a seed corner, its nearest neighbour and the nearest one roughly
//!    perpendicular to it give the grid cells (0, 0), (1, 0), (0, 1); every empty cell next to
//!    the grid is predicted from its filled neighbours (the parallelogram
//!    `p(i−1, j) + p(i, j−1) − p(i−1, j−1)` or the extrapolation `2 p(i−1) − p(i−2)`, averaged)
//!    and takes the nearest unused corner within 0.3 × the local spacing. Seeds are tried in
//!    the order of their response until a grid of exactly `cols × rows` corners fills its
//!    bounding box; anything smaller is a partial board ([`BoardStatus::Partial`]), anything
//!    larger is not this board ([`BoardStatus::Mismatch`]).
//! 5. **Numbering**: the grid is made right-handed in the image (column direction × row
//!    direction > 0 with y down, as the board is seen from its printed side), turned by 90° when
//!    its long side is the rows, and of the two labellings left (the board turned by 180°) the
//!    one whose outer square at corner 0 is dark is kept. That square and the one at the last
//!    corner differ in colour exactly when `cols + rows` is odd; for a board where they do not
//!    (or a square board, which also turns by 90°), corner 0 is the one nearest the image's
//!    top-left — the fixed planar board is the same point set under those turns, so a
//!    calibration does not depend on the choice.
//!
//! Corner `k = row · cols + col` is at board coordinates `(col · square, row · square, 0)`
//! ([`Chessboard::board_points`]), OpenCV's object points. Pixel convention: integers at pixel
//! centres ([`super::grey`]); OpenCV's corners are in the same convention.

use std::collections::BTreeMap;

use nalgebra::{Matrix2, Matrix6, Point3, Vector6};

use super::grey::GreyImage;
use crate::error::CalibError;

/// The design: inner corners per row and per column, and the square's side (range units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chessboard {
    pub cols: usize,
    pub rows: usize,
    pub square: f64,
}

impl Chessboard {
    /// Board coordinates of the corners in numbering order (module doc).
    pub fn board_points(&self) -> Vec<Point3<f64>> {
        (0..self.rows)
            .flat_map(|r| {
                (0..self.cols)
                    .map(move |c| Point3::new(c as f64 * self.square, r as f64 * self.square, 0.0))
            })
            .collect()
    }

    /// Does a turn of the board by 180° leave its colours unchanged (module doc, step 5)?
    pub fn is_symmetric(&self) -> bool {
        (self.cols + self.rows) % 2 == 0 || self.cols == self.rows
    }
}

/// Options of [`detect_chessboard`].
#[derive(Debug, Clone, PartialEq)]
pub struct ChessboardOptions {
    /// σ of the Gaussian smoothing (px).
    pub smoothing_px: f64,
    /// Half side of the saddle-fit window (px).
    pub refine_radius_px: usize,
    /// Smallest corner contrast, in DN of an 8-bit image (scaled for 16-bit).
    pub min_contrast: f64,
    /// Seeds tried before giving up.
    pub max_seeds: usize,
}

impl Default for ChessboardOptions {
    fn default() -> Self {
        Self {
            smoothing_px: 1.5,
            refine_radius_px: 4,
            min_contrast: 25.0,
            max_seeds: 40,
        }
    }
}

/// One inner corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    /// `row · cols + col`.
    pub id: u32,
    /// Sub-pixel position (px, integers at pixel centres).
    pub px: [f64; 2],
    /// σ of the saddle point per axis (px).
    pub sigma_px: f64,
    /// Estimated contrast (DN).
    pub contrast: f64,
}

/// Whether the board was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoardStatus {
    Found,
    /// The largest grid had `corners` of the board's corners.
    Partial {
        corners: usize,
    },
    /// A grid of `cols × rows` corners that is not the board's size.
    Mismatch {
        cols: usize,
        rows: usize,
    },
    /// The board's two outer corner squares could not be told apart (too little contrast).
    OrientationUnresolved,
}

impl std::fmt::Display for BoardStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BoardStatus::Found => write!(f, "found"),
            BoardStatus::Partial { corners } => {
                write!(f, "no full board: the largest grid has {corners} corners")
            }
            BoardStatus::Mismatch { cols, rows } => {
                write!(f, "a grid of {cols} × {rows} corners, not the board's size")
            }
            BoardStatus::OrientationUnresolved => {
                write!(f, "the board's orientation could not be resolved")
            }
        }
    }
}

/// The result of [`detect_chessboard`] on one image.
#[derive(Debug, Clone, PartialEq)]
pub struct ChessboardDetection {
    pub image: String,
    pub width: usize,
    pub height: usize,
    /// Corners that passed the saddle fit and the X-corner test.
    pub candidates: usize,
    pub status: BoardStatus,
    /// The board's corners in numbering order (empty unless [`BoardStatus::Found`]).
    pub corners: Vec<Corner>,
}

/// A row-major f64 image.
struct Plane {
    data: Vec<f64>,
    width: usize,
    height: usize,
}

impl Plane {
    #[inline]
    fn at(&self, x: usize, y: usize) -> f64 {
        self.data[y * self.width + x]
    }

    fn bilinear(&self, x: f64, y: f64) -> Option<f64> {
        if !(x >= 0.0 && y >= 0.0) {
            return None;
        }
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        if x0 + 1 >= self.width || y0 + 1 >= self.height {
            return None;
        }
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let top = self.at(x0, y0) * (1.0 - fx) + self.at(x0 + 1, y0) * fx;
        let bottom = self.at(x0, y0 + 1) * (1.0 - fx) + self.at(x0 + 1, y0 + 1) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }
}

/// Separable Gaussian smoothing (σ px, kernel ±3σ, edges clamped).
fn smooth(image: &GreyImage, sigma: f64) -> Plane {
    let (w, h) = (image.width(), image.height());
    let radius = (3.0 * sigma).ceil().max(1.0) as isize;
    let kernel: Vec<f64> = (-radius..=radius)
        .map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let norm: f64 = kernel.iter().sum();
    let kernel: Vec<f64> = kernel.iter().map(|k| k / norm).collect();
    let raw: Vec<f64> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| image.get(x, y).unwrap_or(0.0))
        .collect();
    let clamp = |v: isize, n: usize| v.clamp(0, n as isize - 1) as usize;
    let mut rows = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            rows[y * w + x] = kernel
                .iter()
                .enumerate()
                .map(|(k, c)| c * raw[y * w + clamp(x as isize + k as isize - radius, w)])
                .sum();
        }
    }
    let mut data = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            data[y * w + x] = kernel
                .iter()
                .enumerate()
                .map(|(k, c)| c * rows[clamp(y as isize + k as isize - radius, h) * w + x])
                .sum();
        }
    }
    Plane {
        data,
        width: w,
        height: h,
    }
}

/// `−det H` of the smoothed image (0 on the 1-px border).
fn saddle_response(g: &Plane) -> Vec<f64> {
    let (w, h) = (g.width, g.height);
    let mut s = vec![0.0; w * h];
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let c = g.at(x, y);
            let ixx = g.at(x + 1, y) - 2.0 * c + g.at(x - 1, y);
            let iyy = g.at(x, y + 1) - 2.0 * c + g.at(x, y - 1);
            let ixy = (g.at(x + 1, y + 1) - g.at(x + 1, y - 1) - g.at(x - 1, y + 1)
                + g.at(x - 1, y - 1))
                / 4.0;
            s[y * w + x] = ixy * ixy - ixx * iyy;
        }
    }
    s
}

/// The saddle point of a quadratic fitted around `start` (module doc, step 2): position and σ
/// per axis (px).
fn refine_saddle(g: &Plane, start: [f64; 2], w: usize) -> Option<([f64; 2], f64)> {
    let wi = w as isize;
    let offsets: Vec<(f64, f64)> = (-wi..=wi)
        .flat_map(|dy| (-wi..=wi).map(move |dx| (dx as f64, dy as f64)))
        .collect();
    let row = |(x, y): (f64, f64)| Vector6::new(x * x, x * y, y * y, x, y, 1.0);
    let ata: Matrix6<f64> = offsets.iter().map(|&o| row(o) * row(o).transpose()).sum();
    let inv = ata.try_inverse()?;
    let mut centre = start;
    let mut values = vec![0.0; offsets.len()];
    for _ in 0..MAX_SADDLE_ITERATIONS {
        // The window is sampled (bilinear) centred on the current estimate, so that the fit is
        // symmetric about the corner at convergence.
        for (v, &(dx, dy)) in values.iter_mut().zip(&offsets) {
            *v = g.bilinear(centre[0] + dx, centre[1] + dy)?;
        }
        let atb: Vector6<f64> = offsets.iter().zip(&values).map(|(&o, &v)| row(o) * v).sum();
        let q = inv * atb;
        let (a, b, c, d, e) = (q[0], q[1], q[2], q[3], q[4]);
        if 4.0 * a * c - b * b >= 0.0 {
            return None;
        }
        let m = Matrix2::new(2.0 * a, b, b, 2.0 * c);
        let m_inv = m.try_inverse()?;
        let p = -(m_inv * nalgebra::Vector2::new(d, e));
        if p.x.abs() > w as f64 || p.y.abs() > w as f64 {
            return None;
        }
        centre = [centre[0] + p.x, centre[1] + p.y];
        if (centre[0] - start[0]).abs() > w as f64 || (centre[1] - start[1]).abs() > w as f64 {
            return None;
        }
        if p.norm() < SADDLE_CONVERGED_PX {
            // Residual σ of the fit, propagated to p through dp/d(d, e) = −M⁻¹ (a, b, c held).
            let ss: f64 = offsets
                .iter()
                .zip(&values)
                .map(|(&o, &v)| (v - row(o).dot(&q)).powi(2))
                .sum();
            let s2 = ss / (offsets.len() as f64 - 6.0);
            let cov_de = Matrix2::new(inv[(3, 3)], inv[(3, 4)], inv[(4, 3)], inv[(4, 4)]) * s2;
            let cov_p = m_inv * cov_de * m_inv.transpose();
            let sigma = (0.5 * (cov_p[(0, 0)] + cov_p[(1, 1)])).max(0.0).sqrt();
            return Some((centre, sigma));
        }
    }
    None
}

/// Iterations of the saddle fit, and the step (px) below which it has converged.
const MAX_SADDLE_ITERATIONS: usize = 20;
const SADDLE_CONVERGED_PX: f64 = 1e-3;

/// Samples on the circle of the X-corner test.
const RING_SAMPLES: usize = 32;

/// The X-corner test (module doc, step 3): the contrast (DN) when `p` passes.
fn x_corner_contrast(g: &Plane, p: [f64; 2], radius: f64, min_contrast: f64) -> Option<f64> {
    let mut v = [0.0; RING_SAMPLES];
    for (k, s) in v.iter_mut().enumerate() {
        let t = 2.0 * std::f64::consts::PI * k as f64 / RING_SAMPLES as f64;
        *s = g.bilinear(p[0] + radius * t.cos(), p[1] + radius * t.sin())?;
    }
    let mean = v.iter().sum::<f64>() / RING_SAMPLES as f64;
    let bright: Vec<bool> = v.iter().map(|&s| s > mean).collect();
    let changes = (0..RING_SAMPLES)
        .filter(|&k| bright[k] != bright[(k + 1) % RING_SAMPLES])
        .count();
    if changes != 4 {
        return None;
    }
    let half = RING_SAMPLES / 2;
    let agree = (0..half).filter(|&k| bright[k] == bright[k + half]).count();
    if (agree as f64) < 0.8 * half as f64 {
        return None;
    }
    let (mut hi, mut nh, mut lo, mut nl) = (0.0, 0, 0.0, 0);
    for (&s, &b) in v.iter().zip(&bright) {
        if b {
            hi += s;
            nh += 1;
        } else {
            lo += s;
            nl += 1;
        }
    }
    let contrast = hi / nh.max(1) as f64 - lo / nl.max(1) as f64;
    (contrast >= min_contrast).then_some(contrast)
}

type Cell = (i32, i32);

/// Grows a grid from `seed` over `points` (module doc, step 4): cell → point index.
fn grow(points: &[[f64; 2]], seed: usize) -> BTreeMap<Cell, usize> {
    let dist = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let s = points[seed];
    let mut order: Vec<usize> = (0..points.len()).filter(|&k| k != seed).collect();
    order.sort_by(|&a, &b| dist(points[a], s).total_cmp(&dist(points[b], s)));
    let mut grid = BTreeMap::new();
    let Some(&first) = order.first() else {
        return grid;
    };
    let u = [points[first][0] - s[0], points[first][1] - s[1]];
    let du = dist(points[first], s);
    let second = order[1..].iter().copied().find(|&k| {
        let v = [points[k][0] - s[0], points[k][1] - s[1]];
        let dv = dist(points[k], s);
        let cos = (u[0] * v[0] + u[1] * v[1]) / (du * dv);
        cos.abs() < 0.5 && dv < 2.0 * du
    });
    let Some(second) = second else {
        return grid;
    };
    let mut used = vec![false; points.len()];
    for (cell, k) in [((0, 0), seed), ((1, 0), first), ((0, 1), second)] {
        grid.insert(cell, k);
        used[k] = true;
    }
    const DIRS: [Cell; 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];
    loop {
        let mut frontier: Vec<Cell> = grid
            .keys()
            .flat_map(|&(i, j)| DIRS.iter().map(move |&(di, dj)| (i + di, j + dj)))
            .filter(|c| !grid.contains_key(c))
            .collect();
        frontier.sort_unstable();
        frontier.dedup();
        let mut added = false;
        for cell in frontier {
            let at = |c: Cell| grid.get(&c).map(|&k| points[k]);
            let mut predictions = Vec::new();
            let mut spacing = f64::INFINITY;
            for &(di, dj) in &DIRS {
                let n1 = (cell.0 - di, cell.1 - dj);
                let n2 = (cell.0 - 2 * di, cell.1 - 2 * dj);
                if let (Some(a), Some(b)) = (at(n1), at(n2)) {
                    predictions.push([2.0 * a[0] - b[0], 2.0 * a[1] - b[1]]);
                    spacing = spacing.min(dist(a, b));
                }
            }
            for (d1, d2) in [
                ((1, 0), (0, 1)),
                ((1, 0), (0, -1)),
                ((-1, 0), (0, 1)),
                ((-1, 0), (0, -1)),
            ] {
                let a = at((cell.0 - d1.0, cell.1 - d1.1));
                let b = at((cell.0 - d2.0, cell.1 - d2.1));
                let c = at((cell.0 - d1.0 - d2.0, cell.1 - d1.1 - d2.1));
                if let (Some(a), Some(b), Some(c)) = (a, b, c) {
                    predictions.push([a[0] + b[0] - c[0], a[1] + b[1] - c[1]]);
                    spacing = spacing.min(dist(a, c)).min(dist(b, c));
                }
            }
            if predictions.is_empty() {
                continue;
            }
            let n = predictions.len() as f64;
            let pred = [
                predictions.iter().map(|p| p[0]).sum::<f64>() / n,
                predictions.iter().map(|p| p[1]).sum::<f64>() / n,
            ];
            let best = (0..points.len())
                .filter(|&k| !used[k])
                .min_by(|&a, &b| dist(points[a], pred).total_cmp(&dist(points[b], pred)));
            if let Some(k) = best {
                if dist(points[k], pred) < 0.3 * spacing {
                    grid.insert(cell, k);
                    used[k] = true;
                    added = true;
                }
            }
        }
        if !added {
            return grid;
        }
    }
}

/// Detects the chessboard `board` in `image` (named `name` in the result; module doc).
pub fn detect_chessboard(
    image: &GreyImage,
    name: &str,
    board: &Chessboard,
    options: &ChessboardOptions,
) -> Result<ChessboardDetection, CalibError> {
    check_options(board, options)?;
    let scale = image.max_value() / 255.0;
    let min_contrast = options.min_contrast * scale;
    let sigma = options.smoothing_px;
    let g = smooth(image, sigma);
    let (w, h) = (g.width, g.height);
    let s = saddle_response(&g);
    // Candidates: local maxima of the response above the contrast floor.
    let floor = (min_contrast / (std::f64::consts::PI * sigma * sigma)).powi(2);
    let nms = 3usize;
    let mut peaks: Vec<(f64, [f64; 2])> = Vec::new();
    for y in nms..h.saturating_sub(nms) {
        for x in nms..w.saturating_sub(nms) {
            let v = s[y * w + x];
            if v < floor {
                continue;
            }
            let is_max = (y - nms..=y + nms).all(|yy| {
                (x - nms..=x + nms).all(|xx| {
                    let o = s[yy * w + xx];
                    o < v || (o == v && (yy, xx) >= (y, x))
                })
            });
            if is_max {
                peaks.push((v, [x as f64, y as f64]));
            }
        }
    }
    let radius = options.refine_radius_px;
    let mut corners: Vec<(f64, [f64; 2], f64, f64)> = Vec::new();
    for (v, p) in peaks {
        let Some((q, sig)) = refine_saddle(&g, p, radius) else {
            continue;
        };
        let Some(contrast) = x_corner_contrast(&g, q, 2.0 * radius as f64, min_contrast) else {
            continue;
        };
        // Two peaks refined onto one saddle: keep the first (stronger after the sort below).
        if corners
            .iter()
            .any(|c| (c.1[0] - q[0]).powi(2) + (c.1[1] - q[1]).powi(2) < 1.0)
        {
            continue;
        }
        corners.push((v, q, sig, contrast));
    }
    corners.sort_by(|a, b| b.0.total_cmp(&a.0));
    let points: Vec<[f64; 2]> = corners.iter().map(|c| c.1).collect();
    let needed = board.cols * board.rows;
    let mut best_partial = 0usize;
    let mut mismatch = None;
    let mut result = ChessboardDetection {
        image: name.to_string(),
        width: w,
        height: h,
        candidates: points.len(),
        status: BoardStatus::Partial { corners: 0 },
        corners: Vec::new(),
    };
    for seed in 0..points.len().min(options.max_seeds) {
        let grid = grow(&points, seed);
        let windows: Vec<_> = board_windows(&grid, board)
            .into_iter()
            .filter(|(cells, ni, nj)| {
                alternates(cells, &points, *ni, *nj, &g)
                    && edges_alternate(cells, &points, *ni, *nj, &g, min_contrast)
            })
            .collect();
        if windows.len() != 1 {
            let (i0, i1) = min_max(grid.keys().map(|c| c.0));
            let (j0, j1) = min_max(grid.keys().map(|c| c.1));
            let (ni, nj) = ((i1 - i0 + 1) as usize, (j1 - j0 + 1) as usize);
            if windows.len() > 1 {
                mismatch = Some((ni, nj));
            }
            best_partial = best_partial.max(grid.len().min(needed));
            continue;
        }
        let (cells, ni, nj) = &windows[0];
        let (ni, nj) = (*ni, *nj);
        let Some(numbered) = number(cells, &points, ni, nj, board, &g, min_contrast) else {
            result.status = BoardStatus::OrientationUnresolved;
            continue;
        };
        result.status = BoardStatus::Found;
        result.corners = numbered
            .into_iter()
            .enumerate()
            .map(|(id, k)| Corner {
                id: id as u32,
                px: corners[k].1,
                sigma_px: corners[k].2,
                contrast: corners[k].3,
            })
            .collect();
        return Ok(result);
    }
    if result.status != BoardStatus::OrientationUnresolved {
        result.status = match mismatch {
            Some((cols, rows)) => BoardStatus::Mismatch { cols, rows },
            None => BoardStatus::Partial {
                corners: best_partial,
            },
        };
    }
    Ok(result)
}

/// The completely filled board-sized windows of a grown grid (`cols × rows` or
/// `rows × cols` cells), each re-indexed from (0, 0), with its size `(ni, nj)`.
fn board_windows(
    grid: &BTreeMap<Cell, usize>,
    board: &Chessboard,
) -> Vec<(BTreeMap<Cell, usize>, usize, usize)> {
    let (i0, i1) = min_max(grid.keys().map(|c| c.0));
    let (j0, j1) = min_max(grid.keys().map(|c| c.1));
    let mut sizes = vec![(board.cols, board.rows)];
    if board.cols != board.rows {
        sizes.push((board.rows, board.cols));
    }
    let mut windows = Vec::new();
    for (ni, nj) in sizes {
        for a in i0..=i1 + 1 - ni as i32 {
            for b in j0..=j1 + 1 - nj as i32 {
                let full = (a..a + ni as i32)
                    .all(|i| (b..b + nj as i32).all(|j| grid.contains_key(&(i, j))));
                if full {
                    let cells = grid
                        .iter()
                        .filter(|(&(i, j), _)| {
                            i >= a && i < a + ni as i32 && j >= b && j < b + nj as i32
                        })
                        .map(|(&(i, j), &k)| ((i - a, j - b), k))
                        .collect();
                    windows.push((cells, ni, nj));
                }
            }
        }
    }
    windows
}

/// Do the edges between neighbouring corners of a full `ni × nj` grid separate dark from
/// bright with a side that alternates along each grid line, as a chessboard's do? The smoothed
/// image is sampled a quarter of the edge length to either side of its midpoint; the step
/// must be at least half `min_contrast`. (A line of stray corners along the board's outer
/// border has the white margin always on the same side.)
fn edges_alternate(
    cells: &BTreeMap<Cell, usize>,
    points: &[[f64; 2]],
    ni: usize,
    nj: usize,
    g: &Plane,
    min_contrast: f64,
) -> bool {
    let p = |i: usize, j: usize| points[cells[&(i as i32, j as i32)]];
    let step = |a: [f64; 2], b: [f64; 2]| -> Option<f64> {
        let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let n = [-(b[1] - a[1]) * 0.25, (b[0] - a[0]) * 0.25];
        Some(g.bilinear(m[0] + n[0], m[1] + n[1])? - g.bilinear(m[0] - n[0], m[1] - n[1])?)
    };
    let line_ok = |steps: &[Option<f64>]| {
        steps
            .iter()
            .all(|s| s.is_some_and(|s| s.abs() >= 0.5 * min_contrast))
            && steps
                .windows(2)
                .all(|w| w[0].unwrap_or(0.0) * w[1].unwrap_or(0.0) < 0.0)
    };
    let rows_ok = (0..nj).all(|j| {
        let steps: Vec<Option<f64>> = (0..ni - 1).map(|i| step(p(i, j), p(i + 1, j))).collect();
        line_ok(&steps)
    });
    rows_ok
        && (0..ni).all(|i| {
            let steps: Vec<Option<f64>> = (0..nj - 1).map(|j| step(p(i, j), p(i, j + 1))).collect();
            line_ok(&steps)
        })
}

/// Do the squares between the corners of a full `ni × nj` grid alternate dark and bright,
/// as a chessboard's do (the smoothed image at each square's centre, against the median;
/// an even count of squares splits between its two middle values)?
fn alternates(
    cells: &BTreeMap<Cell, usize>,
    points: &[[f64; 2]],
    ni: usize,
    nj: usize,
    g: &Plane,
) -> bool {
    let p = |i: usize, j: usize| points[cells[&(i as i32, j as i32)]];
    let mut squares = Vec::new();
    for i in 0..ni - 1 {
        for j in 0..nj - 1 {
            let q = [p(i, j), p(i + 1, j), p(i, j + 1), p(i + 1, j + 1)];
            let x = q.iter().map(|c| c[0]).sum::<f64>() / 4.0;
            let y = q.iter().map(|c| c[1]).sum::<f64>() / 4.0;
            let Some(v) = g.bilinear(x, y) else {
                return false;
            };
            squares.push(((i + j) % 2 == 0, v));
        }
    }
    let mut values: Vec<f64> = squares.iter().map(|s| s.1).collect();
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let median = 0.5 * (values[(n - 1) / 2] + values[n / 2]);
    let even_bright = squares[0].1 > median;
    squares
        .iter()
        .all(|&(even, v)| (v > median) == (even == even_bright))
}

fn min_max(values: impl Iterator<Item = i32>) -> (i32, i32) {
    values.fold((i32::MAX, i32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// The point indices of a full `ni × nj` grid in numbering order (module doc, step 5), `None`
/// when the 180° turn cannot be resolved on an asymmetric board.
fn number(
    cells: &BTreeMap<Cell, usize>,
    points: &[[f64; 2]],
    ni: usize,
    nj: usize,
    board: &Chessboard,
    g: &Plane,
    min_contrast: f64,
) -> Option<Vec<usize>> {
    let p = |i: usize, j: usize| points[cells[&(i as i32, j as i32)]];
    // (col, row) → (i, j) as a closure over the chosen labelling.
    let a = p(0, 0);
    let (b, c) = (p(1, 0), p(0, 1));
    let cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    // Labelling: col along i and row along j when right-handed, else transposed.
    let (ncol, nrow, transposed) = if cross > 0.0 {
        (ni, nj, false)
    } else {
        (nj, ni, true)
    };
    let base = move |col: usize, row: usize| if transposed { (row, col) } else { (col, row) };
    // Turned by 90° when the long side is the rows: (col', row') = (row, ncol − 1 − col).
    let turned = ncol != board.cols;
    let (ncol, nrow) = if turned { (nrow, ncol) } else { (ncol, nrow) };
    debug_assert!(ncol == board.cols && nrow == board.rows);
    let oriented = move |col: usize, row: usize| {
        if turned {
            base(nrow - 1 - row, col)
        } else {
            base(col, row)
        }
    };
    let at = |col: usize, row: usize| {
        let (i, j) = oriented(col, row);
        p(i, j)
    };
    let (lc, lr) = (ncol - 1, nrow - 1);
    let flip = if board.is_symmetric() {
        let (first, last) = (at(0, 0), at(lc, lr));
        first[0] + first[1] > last[0] + last[1]
    } else {
        // The outer squares beyond corner 0 and beyond the last corner, sampled a quarter of
        // the diagonal outwards (outer squares may be cut by the board's edge).
        let outer = |q: [f64; 2], r: [f64; 2]| {
            let centre = [1.25 * q[0] - 0.25 * r[0], 1.25 * q[1] - 0.25 * r[1]];
            g.bilinear(centre[0], centre[1])
        };
        let v0 = outer(at(0, 0), at(1, 1))?;
        let v1 = outer(at(lc, lr), at(lc - 1, lr - 1))?;
        if (v0 - v1).abs() < 0.5 * min_contrast {
            return None;
        }
        v0 > v1
    };
    let order = (0..nrow)
        .flat_map(|row| (0..ncol).map(move |col| (col, row)))
        .map(|(col, row)| {
            let (col, row) = if flip {
                (lc - col, lr - row)
            } else {
                (col, row)
            };
            let (i, j) = oriented(col, row);
            cells[&(i as i32, j as i32)]
        })
        .collect();
    Some(order)
}

fn check_options(board: &Chessboard, o: &ChessboardOptions) -> Result<(), CalibError> {
    let bad = |name: &'static str, value: f64, message: &'static str| {
        Err(CalibError::InvalidOption {
            name,
            value,
            message,
        })
    };
    if board.cols < 3 || board.rows < 3 {
        return bad(
            "chessboard",
            board.cols.min(board.rows) as f64,
            "a chessboard needs at least 3 × 3 inner corners",
        );
    }
    if !(board.square.is_finite() && board.square > 0.0) {
        return bad("square", board.square, "must be positive");
    }
    if !(o.smoothing_px.is_finite() && o.smoothing_px >= 0.5) {
        return bad("smoothing_px", o.smoothing_px, "must be at least 0.5 px");
    }
    if o.refine_radius_px < 2 {
        return bad(
            "refine_radius_px",
            o.refine_radius_px as f64,
            "must be at least 2 px",
        );
    }
    if !(o.min_contrast.is_finite() && o.min_contrast > 0.0) {
        return bad("min_contrast", o.min_contrast, "must be positive");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    /// A board of `cols × rows` inner corners (square 1, corner (c, r) at board (c, r)) seen
    /// through `h` (board → pixel), 4 × 4 supersampled: black 30 / white 220, one square of white
    /// margin around the outer squares, grey 100 beyond; the square beyond corner 0 is black.
    fn render(cols: usize, rows: usize, h: &Matrix3<f64>, size: [usize; 2]) -> GreyImage {
        let inv = h.try_inverse().unwrap();
        let mut data = vec![0u8; size[0] * size[1]];
        for y in 0..size[1] {
            for x in 0..size[0] {
                let mut sum = 0.0f64;
                for sy in 0..4 {
                    for sx in 0..4 {
                        let p = Vector3::new(
                            x as f64 - 0.375 + 0.25 * sx as f64,
                            y as f64 - 0.375 + 0.25 * sy as f64,
                            1.0,
                        );
                        let b = inv * p;
                        let (u, v) = (b.x / b.z, b.y / b.z);
                        let inside = |t: f64, n: usize, m: f64| t >= -1.0 - m && t < n as f64 + m;
                        sum += if inside(u, cols, 0.0) && inside(v, rows, 0.0) {
                            let (a, c) = (u.floor() as i64, v.floor() as i64);
                            if (a + c).rem_euclid(2) == 0 {
                                30.0
                            } else {
                                220.0
                            }
                        } else if inside(u, cols, 1.0) && inside(v, rows, 1.0) {
                            220.0
                        } else {
                            100.0
                        };
                    }
                }
                data[y * size[0] + x] = (sum / 16.0).round() as u8;
            }
        }
        GreyImage::from_raw8(size[0], size[1], data, "board").unwrap()
    }

    fn project(h: &Matrix3<f64>, u: f64, v: f64) -> [f64; 2] {
        let p = h * Vector3::new(u, v, 1.0);
        [p.x / p.z, p.y / p.z]
    }

    #[test]
    fn corners_are_found_numbered_and_sub_pixel_in_any_orientation() {
        let board = Chessboard {
            cols: 9,
            rows: 6,
            square: 1.0,
        };
        // A tilted view (perspective), then the same turned by 90°, 180° and 270° in the image.
        let base = Matrix3::new(30.0, 4.0, 0.0, -3.0, 28.0, 0.0, 0.004, 0.006, 1.0);
        for turn in 0..4 {
            let (s, c) = (std::f64::consts::FRAC_PI_2 * turn as f64).sin_cos();
            let rot = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
            let centre = Matrix3::new(1.0, 0.0, 240.0, 0.0, 1.0, 240.0, 0.0, 0.0, 1.0);
            let shift = Matrix3::new(1.0, 0.0, -4.0, 0.0, 1.0, -2.5, 0.0, 0.0, 1.0);
            let h = centre * rot * base * shift;
            let image = render(9, 6, &h, [480, 480]);
            let d =
                detect_chessboard(&image, "board", &board, &ChessboardOptions::default()).unwrap();
            assert_eq!(d.status, BoardStatus::Found, "turn {turn}");
            assert_eq!(d.corners.len(), 54);
            let mut sum2 = 0.0;
            for corner in &d.corners {
                let (col, row) = (corner.id as usize % 9, corner.id as usize / 9);
                let truth = project(&h, col as f64, row as f64);
                let e2 = (corner.px[0] - truth[0]).powi(2) + (corner.px[1] - truth[1]).powi(2);
                assert!(
                    e2.sqrt() < 0.15,
                    "turn {turn}: corner {} off by {}",
                    corner.id,
                    e2.sqrt()
                );
                sum2 += e2;
            }
            let rms = (sum2 / 54.0).sqrt();
            assert!(rms < 0.05, "turn {turn}: RMS {rms} px");
        }
    }

    #[test]
    fn a_partial_board_is_not_found() {
        let board = Chessboard {
            cols: 9,
            rows: 6,
            square: 1.0,
        };
        let h = Matrix3::new(30.0, 0.0, 100.0, 0.0, 30.0, 100.0, 0.0, 0.0, 1.0);
        // A 9 × 4 board rendered: the 9 × 6 design is not in the image.
        let image = render(9, 4, &h, [480, 360]);
        let d = detect_chessboard(&image, "half", &board, &ChessboardOptions::default()).unwrap();
        assert!(
            matches!(d.status, BoardStatus::Partial { .. }),
            "{:?}",
            d.status
        );
        assert!(d.corners.is_empty());
        // The 9 × 4 board itself is found.
        let small = Chessboard { rows: 4, ..board };
        let d = detect_chessboard(&image, "half", &small, &ChessboardOptions::default()).unwrap();
        assert_eq!(d.status, BoardStatus::Found);
        assert_eq!(d.corners[0].px.map(f64::round), [100.0, 100.0]);
    }
}
