//! The Schur complement on the eliminated blocks (points).
//!
//! With the tangent unknowns split into reduced blocks c (cameras) and eliminated blocks e
//! (points), the damped normal equations are
//!
//! ```text
//! [ U  W ] [δc]     [g_c]        U = J_cᵀJ_c + μD_c,  W = J_cᵀJ_e,
//! [ Wᵀ V ] [δe] = − [g_e],       V = J_eᵀJ_e + μD_e  (block diagonal: one block per point)
//! ```
//!
//! and are solved as `S δc = rhs` with `S = U − W V⁻¹ Wᵀ`, `rhs = −g_c + W V⁻¹ g_e`, then
//! `δe = V⁻¹(−g_e − Wᵀδc)`.
//!
//! Storage. Each eliminated block e has the list of distinct reduced blocks it shares a
//! residual with; for each such pair a *W entry* holds `W_ceᵀ = J_eᵀJ_c` and
//! `Y_ceᵀ = V_e⁻¹ W_ceᵀ`, both row-major t_e × t_c (transposed, so the products below run
//! along the long camera dimension and vectorise). `S` is kept as its lower block triangle (row ≥ col in reduced order),
//! each block row-major t_row × t_col, sorted by (col, row).
//!
//! Parallelism. The eliminated blocks (and the residuals without one) are split into a fixed
//! number of *work chunks*, independent of the thread count. Each chunk forms, point by point
//! while the point's W and Y are in cache, its own partial `S_k` and `rhs_k`; the partials are
//! then added in chunk order. Every sum therefore runs in the same order for any number of
//! threads, and the result is bitwise reproducible.

use std::ops::Range;

use rayon::prelude::*;

pub(crate) use super::layout::MAX_ELIMINATED_TANGENT;
use super::layout::{Layout, NONE};
use super::shared::SharedMut;
use super::small::{add_ata, add_atb, add_atv, invert_spd, set_ab, sub_atb, with_block_shape};

/// Upper bound on the work chunks (and so on the partial copies of S).
const MAX_WORK_CHUNKS: usize = 8;
/// Memory the partial copies of S may take together.
const PARTIAL_S_BUDGET_BYTES: usize = 256 << 20;
/// S values per task when the partials are added.
const SUM_SEGMENT: usize = 4096;

#[derive(Debug, Clone, Copy)]
pub(crate) struct SBlock {
    /// Reduced indices (positions in `Layout::reduced_blocks`), `row ≥ col`.
    pub row: usize,
    pub col: usize,
    /// Start in `s_values`, row-major `t_row × t_col`.
    pub offset: usize,
}

/// A term `J_aᵀ J_b` of two slots of one residual, added at `s_offset`.
#[derive(Debug, Clone, Copy)]
struct ResidualPair {
    a: usize,
    b: usize,
    s_offset: usize,
}

/// A term `−Y_i W_jᵀ = −(Y_iᵀ)ᵀ W_jᵀ` of two W entries of one point, added at `s_offset`.
#[derive(Debug, Clone, Copy)]
struct PointPair {
    i: usize,
    j: usize,
    s_offset: usize,
}

/// A work chunk: points and residuals without a point, with its partial S and rhs.
struct WorkChunk {
    /// Positions in `Layout::eliminated_blocks`.
    points: Range<usize>,
    /// Positions in `Schur::orphans`.
    orphans: Range<usize>,
    s_partial: Vec<f64>,
    rhs_partial: Vec<f64>,
}

pub(crate) struct Schur {
    /// Per eliminated block (in `Layout::eliminated_blocks` order): its W entries.
    e_w_ptr: Vec<usize>,
    /// Per eliminated block: its point pairs.
    e_pair_ptr: Vec<usize>,
    pairs: Vec<PointPair>,
    /// Per W entry: reduced index of its camera and offset into `w_values`/`y_values`.
    w_reduced: Vec<usize>,
    w_offset: Vec<usize>,
    w_values: Vec<f64>,
    y_values: Vec<f64>,
    /// Per eliminated block: offset of its `t_e × t_e` V⁻¹.
    v_offset: Vec<usize>,
    v_inverse: Vec<f64>,
    /// Per slot: its W entry (slots of reduced blocks in residuals with an eliminated block).
    slot_w: Vec<usize>,
    /// Per residual: its reduced-slot pairs (CSR).
    r_pair_ptr: Vec<usize>,
    r_pairs: Vec<ResidualPair>,
    /// Residuals without an eliminated block.
    orphans: Vec<usize>,
    /// Tangent size shared by every reduced block, or 0 when they differ.
    uniform_reduced_tangent: usize,
    chunks: Vec<WorkChunk>,
    pub(crate) s_blocks: Vec<SBlock>,
    /// Start of each reduced block's diagonal S block.
    s_diagonal: Vec<usize>,
    pub(crate) s_values: Vec<f64>,
    /// `rhs` of the reduced system (length `num_reduced`).
    pub(crate) rhs: Vec<f64>,
}

/// Splits `0..n` into `k` contiguous, nearly equal ranges.
fn split(n: usize, k: usize, i: usize) -> Range<usize> {
    (n * i / k)..(n * (i + 1) / k)
}

impl Schur {
    pub(crate) fn new(layout: &Layout) -> Self {
        let nred = layout.reduced_blocks.len();
        let mut reduced_index = vec![NONE; layout.blocks.len()];
        for (k, &b) in layout.reduced_blocks.iter().enumerate() {
            reduced_index[b] = k;
        }
        let tangent_of = |c: usize| layout.blocks[layout.reduced_blocks[c]].tangent;

        // W entries per eliminated block, in order of first appearance over its slots.
        let mut e_w_ptr = vec![0];
        let (mut w_reduced, mut w_offset) = (Vec::new(), Vec::new());
        let mut slot_w = vec![NONE; layout.slots.len()];
        let (mut v_offset, mut vlen, mut wlen) = (Vec::new(), 0, 0);
        let mut seen: Vec<usize> = vec![NONE; nred];
        for &eb in &layout.eliminated_blocks {
            let te = layout.blocks[eb].tangent;
            v_offset.push(vlen);
            vlen += te * te;
            let first = w_reduced.len();
            for &es in layout.slots_of_block(eb) {
                let rl = &layout.residuals[layout.slots[es].residual];
                for si in rl.slots.clone() {
                    let c = reduced_index[layout.slots[si].block];
                    if c == NONE {
                        continue;
                    }
                    if seen[c] == NONE || seen[c] < first {
                        seen[c] = w_reduced.len();
                        w_reduced.push(c);
                        w_offset.push(wlen);
                        wlen += tangent_of(c) * te;
                    }
                    slot_w[si] = seen[c];
                }
            }
            e_w_ptr.push(w_reduced.len());
        }

        let reduced_slots = |rl: &super::layout::ResidualLayout| {
            rl.slots
                .clone()
                .filter(|&s| reduced_index[layout.slots[s].block] != NONE)
        };
        // Pair lists, each pair with its S block (row ≥ col); offsets follow from the pattern.
        let (mut r_pair_ptr, mut r_pairs, mut r_keys) = (vec![0], Vec::new(), Vec::new());
        let mut orphans = Vec::new();
        for (ri, rl) in layout.residuals.iter().enumerate() {
            let has_eliminated = rl.slots.clone().any(|s| {
                layout.blocks[layout.slots[s].block].state == crate::problem::BlockState::Eliminated
            });
            if !has_eliminated {
                orphans.push(ri);
            }
            for sa in reduced_slots(rl) {
                for sb in reduced_slots(rl) {
                    let (ca, cb) = (
                        reduced_index[layout.slots[sa].block],
                        reduced_index[layout.slots[sb].block],
                    );
                    if cb <= ca {
                        r_pairs.push(ResidualPair {
                            a: sa,
                            b: sb,
                            s_offset: 0,
                        });
                        r_keys.push((ca, cb));
                    }
                }
            }
            r_pair_ptr.push(r_pairs.len());
        }
        let (mut e_pair_ptr, mut pairs, mut p_keys) = (vec![0], Vec::new(), Vec::new());
        for k in 0..layout.eliminated_blocks.len() {
            for i in e_w_ptr[k]..e_w_ptr[k + 1] {
                for j in e_w_ptr[k]..e_w_ptr[k + 1] {
                    if w_reduced[j] <= w_reduced[i] {
                        pairs.push(PointPair { i, j, s_offset: 0 });
                        p_keys.push((w_reduced[i], w_reduced[j]));
                    }
                }
            }
            e_pair_ptr.push(pairs.len());
        }

        // S pattern: every diagonal block and every pair's block, column-major (sorted by
        // (col, row)): the distinct rows of each column, found with a stamp per row; a pair then
        // finds its block by binary search (always: `keys` holds every pair's key).
        let mut rows_of: Vec<Vec<usize>> = (0..nred).map(|c| vec![c]).collect();
        let mut stamp = vec![NONE; nred];
        let mut by_col: Vec<Vec<usize>> = vec![Vec::new(); nred];
        for &(r, c) in r_keys.iter().chain(&p_keys) {
            by_col[c].push(r);
        }
        for (c, rows) in by_col.iter().enumerate() {
            stamp[c] = c;
            for &r in rows {
                if stamp[r] != c {
                    stamp[r] = c;
                    rows_of[c].push(r);
                }
            }
        }
        drop(by_col);
        let mut keys: Vec<(usize, usize)> = Vec::new();
        for (c, rows) in rows_of.iter_mut().enumerate() {
            rows.sort_unstable();
            keys.extend(rows.iter().map(|&r| (c, r)));
        }
        let mut s_blocks = Vec::with_capacity(keys.len());
        let mut s_diagonal = vec![0; nred];
        let mut slen = 0;
        for &(col, row) in &keys {
            if row == col {
                s_diagonal[row] = slen;
            }
            s_blocks.push(SBlock {
                row,
                col,
                offset: slen,
            });
            slen += tangent_of(row) * tangent_of(col);
        }
        let offset_of = |&(row, col): &(usize, usize)| {
            keys.binary_search(&(col, row))
                .map_or(0, |i| s_blocks[i].offset)
        };
        for (p, key) in r_pairs.iter_mut().zip(&r_keys) {
            p.s_offset = offset_of(key);
        }
        for (p, key) in pairs.iter_mut().zip(&p_keys) {
            p.s_offset = offset_of(key);
        }

        let uniform_reduced_tangent = match (0..nred).map(tangent_of).min() {
            Some(t) if (0..nred).all(|c| tangent_of(c) == t) => t,
            _ => 0,
        };

        let work = layout.eliminated_blocks.len() + orphans.len();
        let mut k = MAX_WORK_CHUNKS.min(work.max(1));
        while k > 1 && k * (slen + layout.num_reduced) * 8 > PARTIAL_S_BUDGET_BYTES {
            k /= 2;
        }
        let chunks = (0..k)
            .map(|i| WorkChunk {
                points: split(layout.eliminated_blocks.len(), k, i),
                orphans: split(orphans.len(), k, i),
                s_partial: vec![0.0; slen],
                rhs_partial: vec![0.0; layout.num_reduced],
            })
            .collect();

        Self {
            e_w_ptr,
            e_pair_ptr,
            pairs,
            w_reduced,
            w_offset,
            w_values: vec![0.0; wlen],
            y_values: vec![0.0; wlen],
            v_offset,
            v_inverse: vec![0.0; vlen],
            slot_w,
            r_pair_ptr,
            r_pairs,
            orphans,
            uniform_reduced_tangent,
            chunks,
            s_blocks,
            s_diagonal,
            s_values: vec![0.0; slen],
            rhs: vec![0.0; layout.num_reduced],
        }
    }

    /// Forms `S` and `rhs` from the Jacobian, gradient and damping `μD` (per tangent scalar).
    /// Returns false when some `V_e` is not positive definite.
    pub(crate) fn reduce(
        &mut self,
        layout: &Layout,
        jacobian: &[f64],
        gradient: &[f64],
        damping: &[f64],
    ) -> bool {
        let w_values = SharedMut::new(&mut self.w_values);
        let y_values = SharedMut::new(&mut self.y_values);
        let v_inverse = SharedMut::new(&mut self.v_inverse);
        let ctx = PointContext {
            layout,
            jacobian,
            gradient,
            damping,
            e_w_ptr: &self.e_w_ptr,
            e_pair_ptr: &self.e_pair_ptr,
            pairs: &self.pairs,
            w_reduced: &self.w_reduced,
            w_offset: &self.w_offset,
            v_offset: &self.v_offset,
            slot_w: &self.slot_w,
            r_pair_ptr: &self.r_pair_ptr,
            r_pairs: &self.r_pairs,
            w_values: &w_values,
            y_values: &y_values,
            v_inverse: &v_inverse,
        };
        let (orphans, uniform) = (&self.orphans, self.uniform_reduced_tangent);
        let ok = self
            .chunks
            .par_iter_mut()
            .map(|chunk| {
                chunk.s_partial.fill(0.0);
                chunk.rhs_partial.fill(0.0);
                for k in chunk.points.clone() {
                    let te = layout.blocks[layout.eliminated_blocks[k]].tangent;
                    // Constant sizes for the common case let the kernels unroll.
                    let ok = match (te, uniform) {
                        (3, 9) => ctx.eliminate(k, 3, 9, chunk),
                        (3, 6) => ctx.eliminate(k, 3, 6, chunk),
                        (3, _) => ctx.eliminate(k, 3, 0, chunk),
                        _ => ctx.eliminate(k, te, 0, chunk),
                    };
                    if !ok {
                        return false;
                    }
                }
                for &ri in &orphans[chunk.orphans.clone()] {
                    ctx.add_residual_pairs(ri, uniform == 0, &mut chunk.s_partial);
                }
                true
            })
            .reduce(|| true, |a, b| a && b);
        if !ok {
            return false;
        }

        // S = Σ_k S_k (in chunk order) + μD on the diagonal; rhs = −g_c + Σ_k rhs_k.
        let chunks = &self.chunks;
        self.s_values
            .par_chunks_mut(SUM_SEGMENT)
            .enumerate()
            .for_each(|(seg, out)| {
                let start = seg * SUM_SEGMENT;
                out.copy_from_slice(&chunks[0].s_partial[start..start + out.len()]);
                for c in &chunks[1..] {
                    for (o, v) in out.iter_mut().zip(&c.s_partial[start..]) {
                        *o += v;
                    }
                }
            });
        for (c, &cb) in layout.reduced_blocks.iter().enumerate() {
            let b = &layout.blocks[cb];
            let t = b.tangent;
            let d = &mut self.s_values[self.s_diagonal[c]..self.s_diagonal[c] + t * t];
            for i in 0..t {
                d[i * t + i] += damping[b.tangent_offset + i];
            }
        }
        for (i, o) in self.rhs.iter_mut().enumerate() {
            *o = -gradient[i];
            for c in chunks {
                *o += c.rhs_partial[i];
            }
        }
        true
    }

    /// `Cov(δe_k) = V⁻¹ + Σ_c Σ_c' Yᵀ_c C_cc' Y_c'` (t_e × t_e, row-major, into `out`) for
    /// eliminated block k, given the reduced covariance `C = S⁻¹` (column-major n × n), after a
    /// [`Schur::reduce`] with zero damping.
    pub(crate) fn eliminated_covariance(
        &self,
        layout: &Layout,
        k: usize,
        reduced_covariance: &[f64],
        out: &mut [f64],
    ) {
        let n = layout.num_reduced;
        let te = layout.blocks[layout.eliminated_blocks[k]].tangent;
        out[..te * te]
            .copy_from_slice(&self.v_inverse[self.v_offset[k]..self.v_offset[k] + te * te]);
        let ws = self.e_w_ptr[k]..self.e_w_ptr[k + 1];
        let block = |w: usize| &layout.blocks[layout.reduced_blocks[self.w_reduced[w]]];
        let widest = ws.clone().map(|w| block(w).tangent).max().unwrap_or(0);
        let mut inner = vec![0.0; widest * te];
        for wi in ws.clone() {
            let ci = block(wi);
            let yi = &self.y_values[self.w_offset[wi]..self.w_offset[wi] + te * ci.tangent];
            for wj in ws.clone() {
                let cj = block(wj);
                let yj = &self.y_values[self.w_offset[wj]..self.w_offset[wj] + te * cj.tangent];
                let c = &reduced_covariance[cj.tangent_offset * n + ci.tangent_offset..];
                with_block_shape!((ti = ci.tangent, in [3, 6, 9, 10], tj = cj.tangent, in [3, 6, 9, 10]) => {
                    match te {
                        3 => add_pair_covariance(c, n, yi, yj, ti, tj, 3, &mut inner, out),
                        _ => add_pair_covariance(c, n, yi, yj, ti, tj, te, &mut inner, out),
                    }
                });
            }
        }
    }

    /// The cross cofactors of eliminated block `k` with each reduced block that observes it,
    /// `Q_ec = −Σ_j Y_j Q_{c_j c}` (row-major `te × t_c`, scaled variables), given the reduced
    /// cofactor `reduced_covariance` (column-major `n × n`). Returns (reduced block index in
    /// [`Layout::blocks`], block) pairs.
    pub(crate) fn eliminated_cross(
        &self,
        layout: &Layout,
        k: usize,
        reduced_covariance: &[f64],
    ) -> Vec<(usize, Vec<f64>)> {
        let n = layout.num_reduced;
        let te = layout.blocks[layout.eliminated_blocks[k]].tangent;
        let ws = self.e_w_ptr[k]..self.e_w_ptr[k + 1];
        let block = |w: usize| &layout.blocks[layout.reduced_blocks[self.w_reduced[w]]];
        ws.clone()
            .map(|wi| {
                let ci = block(wi);
                let mut out = vec![0.0; te * ci.tangent];
                for wj in ws.clone() {
                    let cj = block(wj);
                    let yj = &self.y_values[self.w_offset[wj]..self.w_offset[wj] + te * cj.tangent];
                    for a in 0..te {
                        for b in 0..ci.tangent {
                            let mut acc = 0.0;
                            for s in 0..cj.tangent {
                                acc += yj[a * cj.tangent + s]
                                    * reduced_covariance
                                        [(ci.tangent_offset + b) * n + cj.tangent_offset + s];
                            }
                            out[a * ci.tangent + b] -= acc;
                        }
                    }
                }
                (layout.reduced_blocks[self.w_reduced[wi]], out)
            })
            .collect()
    }

    /// `δe = V⁻¹(−g_e − Σ_c W_ceᵀ δc)` for every eliminated block, given `δc` in
    /// `step[..num_reduced]`; writes `step[num_reduced..]`.
    pub(crate) fn back_substitute(&self, layout: &Layout, gradient: &[f64], step: &mut [f64]) {
        let nr = layout.num_reduced;
        let (reduced, eliminated) = step.split_at_mut(nr);
        let eliminated = SharedMut::new(eliminated);
        let reduced: &[f64] = reduced;
        layout
            .eliminated_blocks
            .par_iter()
            .enumerate()
            .for_each(|(k, &eb)| {
                let be = &layout.blocks[eb];
                let te = be.tangent;
                let mut rhs = [0.0f64; MAX_ELIMINATED_TANGENT];
                let rhs = &mut rhs[..te];
                for (o, g) in rhs.iter_mut().zip(&gradient[be.tangent_offset..]) {
                    *o = -g;
                }
                for w in self.e_w_ptr[k]..self.e_w_ptr[k + 1] {
                    let cb = &layout.blocks[layout.reduced_blocks[self.w_reduced[w]]];
                    let wt = &self.w_values[self.w_offset[w]..self.w_offset[w] + cb.tangent * te];
                    let dc = &reduced[cb.tangent_offset..cb.tangent_offset + cb.tangent];
                    // rhs −= Wᵀ δc
                    for (q, row) in wt.chunks_exact(cb.tangent).enumerate() {
                        let mut acc = 0.0;
                        for (a, d) in row.iter().zip(dc) {
                            acc += a * d;
                        }
                        rhs[q] -= acc;
                    }
                }
                // SAFETY: each eliminated block owns its step range.
                let out = unsafe {
                    eliminated.range(be.tangent_offset - nr..be.tangent_offset - nr + te)
                };
                out.fill(0.0);
                let v = &self.v_inverse[self.v_offset[k]..self.v_offset[k] + te * te];
                add_atv(v, te, te, rhs, out);
            });
    }
}

/// `out[a][b] += Σ_{r,s} Yt_i[a][r] C_ij[r][s] Yt_j[b][s]` (t_e × t_e, row-major): one term of
/// [`Schur::eliminated_covariance`]. `c` starts at `C[ci][cj]` of the column-major `n × n`
/// reduced covariance; `yi`, `yj` are `Yᵀ` (t_e × t_i, t_e × t_j). `inner[r][b] = Σ_s C[r][s]
/// Yt_j[b][s]` is formed first, once per pair.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn add_pair_covariance(
    c: &[f64],
    n: usize,
    yi: &[f64],
    yj: &[f64],
    ti: usize,
    tj: usize,
    te: usize,
    inner: &mut [f64],
    out: &mut [f64],
) {
    let (yi, yj, inner, out) = (
        &yi[..te * ti],
        &yj[..te * tj],
        &mut inner[..ti * te],
        &mut out[..te * te],
    );
    for r in 0..ti {
        for b in 0..te {
            let mut sum = 0.0;
            for s in 0..tj {
                sum += c[s * n + r] * yj[b * tj + s];
            }
            inner[r * te + b] = sum;
        }
    }
    for a in 0..te {
        for b in 0..te {
            let mut acc = 0.0;
            for r in 0..ti {
                acc += yi[a * ti + r] * inner[r * te + b];
            }
            out[a * te + b] += acc;
        }
    }
}

/// What the per-point elimination reads and writes.
struct PointContext<'a> {
    layout: &'a Layout,
    jacobian: &'a [f64],
    gradient: &'a [f64],
    damping: &'a [f64],
    e_w_ptr: &'a [usize],
    e_pair_ptr: &'a [usize],
    pairs: &'a [PointPair],
    w_reduced: &'a [usize],
    w_offset: &'a [usize],
    v_offset: &'a [usize],
    slot_w: &'a [usize],
    r_pair_ptr: &'a [usize],
    r_pairs: &'a [ResidualPair],
    w_values: &'a SharedMut<'a, f64>,
    y_values: &'a SharedMut<'a, f64>,
    v_inverse: &'a SharedMut<'a, f64>,
}

impl PointContext<'_> {
    fn tangent_of_reduced(&self, c: usize) -> usize {
        self.layout.blocks[self.layout.reduced_blocks[c]].tangent
    }

    /// `J_aᵀJ_b` of every reduced-slot pair of residual `ri` into `s`; `specialise`: dispatch
    /// on the block sizes ([`with_block_shape!`]; for networks whose reduced blocks differ).
    #[inline(always)]
    fn add_residual_pairs(&self, ri: usize, specialise: bool, s: &mut [f64]) {
        let m = self.layout.residuals[ri].m;
        for p in &self.r_pairs[self.r_pair_ptr[ri]..self.r_pair_ptr[ri + 1]] {
            let (sa, sb) = (&self.layout.slots[p.a], &self.layout.slots[p.b]);
            let ta = self.layout.blocks[sa.block].tangent;
            let tb = self.layout.blocks[sb.block].tangent;
            let out = &mut s[p.s_offset..p.s_offset + ta * tb];
            if p.a == p.b {
                with_block_shape!(if specialise, (ta = ta, in [3, 6, 9, 10], rows = m, in [2]) => {
                    add_ata(&self.jacobian[sa.jac_offset..sa.jac_offset + rows * ta], rows, ta, out)
                });
            } else {
                with_block_shape!(if specialise, (ta = ta, in [3, 6, 9, 10], tb = tb, in [3, 6, 9, 10]) => {
                    let ja = &self.jacobian[sa.jac_offset..sa.jac_offset + m * ta];
                    let jb = &self.jacobian[sb.jac_offset..sb.jac_offset + m * tb];
                    add_atb(ja, ta, jb, tb, m, out)
                });
            }
        }
    }

    /// Eliminates point `k` into the chunk's partial S and rhs: V⁻¹, W, Y = W V⁻¹, the
    /// residual pairs of its residuals, `−Y_i W_jᵀ` and `Y_i g_e`. `te` is the point's tangent
    /// size and `tc`, when non-zero, the tangent size of every reduced block (a constant at
    /// the call site, so the loops are specialised).
    #[inline(always)]
    fn eliminate(&self, k: usize, te: usize, tc: usize, chunk: &mut WorkChunk) -> bool {
        let layout = self.layout;
        let eb = layout.eliminated_blocks[k];
        let be = &layout.blocks[eb];
        let ws = self.e_w_ptr[k]..self.e_w_ptr[k + 1];
        let tc_of = |w: usize| {
            if tc != 0 {
                tc
            } else {
                self.tangent_of_reduced(self.w_reduced[w])
            }
        };
        let wrange = if ws.is_empty() {
            0..0
        } else {
            self.w_offset[ws.start]..self.w_offset[ws.end - 1] + tc_of(ws.end - 1) * te
        };
        // SAFETY: each point owns its V block and its W/Y entries; points are in one chunk.
        let w_all = unsafe { self.w_values.range(wrange.clone()) };
        let y_all = unsafe { self.y_values.range(wrange.clone()) };
        let v = unsafe {
            self.v_inverse
                .range(self.v_offset[k]..self.v_offset[k] + te * te)
        };
        w_all.fill(0.0);
        v.fill(0.0);
        for &es in layout.slots_of_block(eb) {
            let s = &layout.slots[es];
            let rl = &layout.residuals[s.residual];
            let m = rl.m;
            let je = &self.jacobian[s.jac_offset..s.jac_offset + m * te];
            add_ata(je, m, te, v);
            for si in rl.slots.clone() {
                let w = self.slot_w[si];
                if w == NONE {
                    continue;
                }
                let sc = &layout.slots[si];
                let o = self.w_offset[w] - wrange.start;
                with_block_shape!(if tc == 0, (t = tc_of(w), in [3, 6, 9, 10], rows = m, in [2]) => {
                    let jc = &self.jacobian[sc.jac_offset..sc.jac_offset + rows * t];
                    add_atb(je, te, jc, t, rows, &mut w_all[o..o + t * te]);
                });
            }
            self.add_residual_pairs(s.residual, tc == 0, &mut chunk.s_partial);
        }
        for d in 0..te {
            v[d * te + d] += self.damping[be.tangent_offset + d];
        }
        let mut work = [0.0; MAX_ELIMINATED_TANGENT * MAX_ELIMINATED_TANGENT];
        if !invert_spd(v, te, &mut work) {
            return false;
        }
        let ge = &self.gradient[be.tangent_offset..be.tangent_offset + te];
        for w in ws.clone() {
            let o = self.w_offset[w] - wrange.start;
            let c = &layout.blocks[layout.reduced_blocks[self.w_reduced[w]]];
            with_block_shape!(if tc == 0, (t = tc_of(w), in [3, 6, 9, 10], point = te, in [3]) => {
                let v = &v[..point * point];
                // Yᵀ = V⁻¹ Wᵀ
                set_ab(v, &w_all[o..], point, t, point, &mut y_all[o..]);
                // rhs_c += Y g_e = (Yᵀ)ᵀ g_e
                let out = &mut chunk.rhs_partial[c.tangent_offset..c.tangent_offset + t];
                add_atv(&y_all[o..o + t * point], point, t, ge, out);
            });
        }
        for p in &self.pairs[self.e_pair_ptr[k]..self.e_pair_ptr[k + 1]] {
            let oi = self.w_offset[p.i] - wrange.start;
            let oj = self.w_offset[p.j] - wrange.start;
            let out = &mut chunk.s_partial[p.s_offset..];
            with_block_shape!(if tc == 0, (ti = tc_of(p.i), in [3, 6, 9, 10], tj = tc_of(p.j), in [3, 6, 9, 10]) => {
                sub_atb(&y_all[oi..], &w_all[oj..], ti, tj, te, out)
            });
        }
        true
    }
}
