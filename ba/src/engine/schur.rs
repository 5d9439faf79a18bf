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
//! residual with; for each such pair a *W entry* holds `W_ce` (t_c × t_e, row-major) and
//! `Y_ce = W_ce V_e⁻¹`. `S` is kept as its lower block triangle (row ≥ col in reduced order),
//! each block row-major t_row × t_col, and each S block has a fixed list of contributions
//! (residual pairs `J_aᵀJ_b`, point pairs `−Y_ce W_c'eᵀ`, and the damping on the diagonal).
//!
//! Parallelism (rayon) is over eliminated blocks for V⁻¹, W, Y and δe, and over S blocks and
//! reduced blocks for S and rhs: every output has exactly one writer, and every sum runs in a
//! fixed order, so the result does not depend on the number of threads.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::layout::{Layout, NONE};
use super::shared::SharedMut;
use super::small::{add_atb, add_atv, invert_spd};

/// One term of an S block.
#[derive(Debug, Clone, Copy)]
enum Contribution {
    /// `J_aᵀ J_b` for two slots of one residual (a on the row block, b on the column block).
    Residual { a: usize, b: usize },
    /// `−Y_i W_jᵀ` for two W entries of one eliminated block (i on the row block).
    Eliminated { i: usize, j: usize },
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct SBlock {
    /// Reduced indices (positions in `Layout::reduced_blocks`), `row ≥ col`.
    pub row: usize,
    pub col: usize,
    /// Start in `s_values`, row-major `t_row × t_col`.
    pub offset: usize,
}

pub(crate) struct Schur {
    /// Per eliminated block (in `Layout::eliminated_blocks` order): its W entries.
    e_w_ptr: Vec<usize>,
    /// Per W entry: reduced index of its camera, offset into `w_values`/`y_values`.
    w_reduced: Vec<usize>,
    w_offset: Vec<usize>,
    /// Per W entry: tangent offset and size of its eliminated block.
    w_eliminated: Vec<(usize, usize)>,
    w_values: Vec<f64>,
    y_values: Vec<f64>,
    /// Per eliminated block: offset of its `t_e × t_e` V⁻¹ (and Cholesky work) block.
    v_offset: Vec<usize>,
    v_inverse: Vec<f64>,
    v_work: Vec<f64>,
    /// Per slot: its W entry (slots of reduced blocks in residuals with an eliminated block).
    slot_w: Vec<usize>,
    /// Per reduced block: the W entries on it (CSR).
    c_w_ptr: Vec<usize>,
    c_w: Vec<usize>,
    pub(crate) s_blocks: Vec<SBlock>,
    s_contrib_ptr: Vec<usize>,
    s_contribs: Vec<Contribution>,
    pub(crate) s_values: Vec<f64>,
    /// `rhs` of the reduced system (length `num_reduced`).
    pub(crate) rhs: Vec<f64>,
    /// Block indices of the eliminated blocks (as `Layout::eliminated_blocks`).
    eliminated_blocks: Vec<usize>,
}

impl Schur {
    pub(crate) fn new(layout: &Layout) -> Self {
        let nred = layout.reduced_blocks.len();
        let mut reduced_index = vec![NONE; layout.blocks.len()];
        for (k, &b) in layout.reduced_blocks.iter().enumerate() {
            reduced_index[b] = k;
        }

        // W entries per eliminated block, in order of first appearance over its slots.
        let mut e_w_ptr = vec![0];
        let (mut w_reduced, mut w_offset, mut w_eliminated) = (Vec::new(), Vec::new(), Vec::new());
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
                        w_eliminated.push((layout.blocks[eb].tangent_offset, te));
                        wlen += layout.blocks[layout.reduced_blocks[c]].tangent * te;
                    }
                    slot_w[si] = seen[c];
                }
            }
            e_w_ptr.push(w_reduced.len());
        }

        // Reduced block → its W entries.
        let mut c_w_ptr = vec![0usize; nred + 1];
        for &c in &w_reduced {
            c_w_ptr[c + 1] += 1;
        }
        for c in 0..nred {
            c_w_ptr[c + 1] += c_w_ptr[c];
        }
        let mut fill = c_w_ptr.clone();
        let mut c_w = vec![0; w_reduced.len()];
        for (w, &c) in w_reduced.iter().enumerate() {
            c_w[fill[c]] = w;
            fill[c] += 1;
        }

        // S pattern and contributions.
        let mut pattern: BTreeMap<(usize, usize), Vec<Contribution>> = BTreeMap::new();
        for c in 0..nred {
            pattern.entry((c, c)).or_default();
        }
        for rl in &layout.residuals {
            for sa in rl.slots.clone() {
                let ca = reduced_index[layout.slots[sa].block];
                if ca == NONE {
                    continue;
                }
                for sb in rl.slots.clone() {
                    let cb = reduced_index[layout.slots[sb].block];
                    if cb == NONE || cb > ca {
                        continue;
                    }
                    pattern
                        .entry((ca, cb))
                        .or_default()
                        .push(Contribution::Residual { a: sa, b: sb });
                }
            }
        }
        for k in 0..layout.eliminated_blocks.len() {
            for i in e_w_ptr[k]..e_w_ptr[k + 1] {
                for j in e_w_ptr[k]..e_w_ptr[k + 1] {
                    let (ci, cj) = (w_reduced[i], w_reduced[j]);
                    if cj > ci {
                        continue;
                    }
                    pattern
                        .entry((ci, cj))
                        .or_default()
                        .push(Contribution::Eliminated { i, j });
                }
            }
        }
        // Column-major block order (col, then row) for the CSC conversion.
        let mut keys: Vec<(usize, usize)> = pattern.keys().copied().collect();
        keys.sort_by_key(|&(r, c)| (c, r));
        let tangent_of = |c: usize| layout.blocks[layout.reduced_blocks[c]].tangent;
        let (mut s_blocks, mut s_contrib_ptr, mut s_contribs) = (Vec::new(), vec![0], Vec::new());
        let mut slen = 0;
        for (row, col) in keys {
            s_blocks.push(SBlock {
                row,
                col,
                offset: slen,
            });
            slen += tangent_of(row) * tangent_of(col);
            s_contribs.extend_from_slice(&pattern[&(row, col)]);
            s_contrib_ptr.push(s_contribs.len());
        }

        Self {
            e_w_ptr,
            w_reduced,
            w_offset,
            w_eliminated,
            w_values: vec![0.0; wlen],
            y_values: vec![0.0; wlen],
            v_offset,
            v_inverse: vec![0.0; vlen],
            v_work: vec![0.0; vlen],
            slot_w,
            c_w_ptr,
            c_w,
            s_blocks,
            s_contrib_ptr,
            s_contribs,
            s_values: vec![0.0; slen],
            rhs: vec![0.0; layout.num_reduced],
            eliminated_blocks: layout.eliminated_blocks.clone(),
        }
    }

    /// Forms `S` and `rhs` from the Jacobian, gradient and damping `μD` (`damping` already
    /// holds μD per tangent scalar). Returns false when some `V_e` is not positive definite.
    pub(crate) fn reduce(
        &mut self,
        layout: &Layout,
        jacobian: &[f64],
        gradient: &[f64],
        damping: &[f64],
    ) -> bool {
        // Phase A: per eliminated block, V⁻¹, W and Y = W V⁻¹.
        let w_values = SharedMut::new(&mut self.w_values);
        let y_values = SharedMut::new(&mut self.y_values);
        let v_inverse = SharedMut::new(&mut self.v_inverse);
        let v_work = SharedMut::new(&mut self.v_work);
        let (e_w_ptr, w_offset, v_offset, slot_w) =
            (&self.e_w_ptr, &self.w_offset, &self.v_offset, &self.slot_w);
        let w_reduced = &self.w_reduced;
        let ok = self
            .eliminated_blocks
            .par_iter()
            .enumerate()
            .map(|(k, &eb)| {
                let be = &layout.blocks[eb];
                let te = be.tangent;
                let ws = e_w_ptr[k]..e_w_ptr[k + 1];
                let wrange = if ws.is_empty() {
                    0..0
                } else {
                    let last = ws.end - 1;
                    let tc = layout.blocks[layout.reduced_blocks[w_reduced[last]]].tangent;
                    w_offset[ws.start]..w_offset[last] + tc * te
                };
                // SAFETY: each eliminated block owns its V block and its W/Y entries.
                let w_all = unsafe { w_values.range(wrange.clone()) };
                let y_all = unsafe { y_values.range(wrange.clone()) };
                let vr = v_offset[k]..v_offset[k] + te * te;
                let v = unsafe { v_inverse.range(vr.clone()) };
                let work = unsafe { v_work.range(vr) };
                w_all.fill(0.0);
                v.fill(0.0);
                for &es in layout.slots_of_block(eb) {
                    let s = &layout.slots[es];
                    let rl = &layout.residuals[s.residual];
                    let je = &jacobian[s.jac_offset..s.jac_offset + rl.m * te];
                    super::small::add_ata(je, rl.m, te, v);
                    for si in rl.slots.clone() {
                        let w = slot_w[si];
                        if w == NONE {
                            continue;
                        }
                        let sc = &layout.slots[si];
                        let tc = layout.blocks[sc.block].tangent;
                        let jc = &jacobian[sc.jac_offset..sc.jac_offset + rl.m * tc];
                        let o = w_offset[w] - wrange.start;
                        add_atb(jc, tc, je, te, rl.m, &mut w_all[o..o + tc * te]);
                    }
                }
                for d in 0..te {
                    v[d * te + d] += damping[be.tangent_offset + d];
                }
                if !invert_spd(v, te, work) {
                    return false;
                }
                // Y = W V⁻¹ per entry.
                for w in ws {
                    let tc = layout.blocks[layout.reduced_blocks[w_reduced[w]]].tangent;
                    let o = w_offset[w] - wrange.start;
                    let (wb, yb) = (&w_all[o..o + tc * te], &mut y_all[o..o + tc * te]);
                    for r in 0..tc {
                        for c in 0..te {
                            let mut acc = 0.0;
                            for k in 0..te {
                                acc += wb[r * te + k] * v[k * te + c];
                            }
                            yb[r * te + c] = acc;
                        }
                    }
                }
                true
            })
            .reduce(|| true, |a, b| a && b);
        if !ok {
            return false;
        }

        // Phase B: S blocks.
        let (w_values, y_values) = (&self.w_values, &self.y_values);
        let s_values = SharedMut::new(&mut self.s_values);
        let (contrib_ptr, contribs) = (&self.s_contrib_ptr, &self.s_contribs);
        let w_eliminated = &self.w_eliminated;
        self.s_blocks.par_iter().enumerate().for_each(|(k, sb)| {
            let tr = layout.blocks[layout.reduced_blocks[sb.row]].tangent;
            let tc = layout.blocks[layout.reduced_blocks[sb.col]].tangent;
            // SAFETY: each S block owns its value range.
            let out = unsafe { s_values.range(sb.offset..sb.offset + tr * tc) };
            out.fill(0.0);
            for c in &contribs[contrib_ptr[k]..contrib_ptr[k + 1]] {
                match *c {
                    Contribution::Residual { a, b } => {
                        let (sa, sb_) = (&layout.slots[a], &layout.slots[b]);
                        let m = layout.residuals[sa.residual].m;
                        add_atb(
                            &jacobian[sa.jac_offset..sa.jac_offset + m * tr],
                            tr,
                            &jacobian[sb_.jac_offset..sb_.jac_offset + m * tc],
                            tc,
                            m,
                            out,
                        );
                    }
                    Contribution::Eliminated { i, j } => {
                        // −Y_i W_jᵀ: (tr × te)(te × tc).
                        let te = w_eliminated[i].1;
                        let yi = &y_values[w_offset[i]..w_offset[i] + tr * te];
                        let wj = &w_values[w_offset[j]..w_offset[j] + tc * te];
                        for r in 0..tr {
                            for cc in 0..tc {
                                let mut acc = 0.0;
                                for q in 0..te {
                                    acc += yi[r * te + q] * wj[cc * te + q];
                                }
                                out[r * tc + cc] -= acc;
                            }
                        }
                    }
                }
            }
            if sb.row == sb.col {
                let off = layout.blocks[layout.reduced_blocks[sb.row]].tangent_offset;
                for d in 0..tr {
                    out[d * tr + d] += damping[off + d];
                }
            }
        });

        // rhs_c = −g_c + Σ_e Y_ce g_e.
        let rhs = SharedMut::new(&mut self.rhs);
        let (c_w_ptr, c_w) = (&self.c_w_ptr, &self.c_w);
        layout
            .reduced_blocks
            .par_iter()
            .enumerate()
            .for_each(|(c, &cb)| {
                let b = &layout.blocks[cb];
                // SAFETY: each reduced block owns its rhs range.
                let out = unsafe { rhs.range(b.tangent_offset..b.tangent_offset + b.tangent) };
                for (o, g) in out.iter_mut().zip(&gradient[b.tangent_offset..]) {
                    *o = -g;
                }
                for &w in &c_w[c_w_ptr[c]..c_w_ptr[c + 1]] {
                    let (eo, te) = w_eliminated[w];
                    let y = &y_values[w_offset[w]..w_offset[w] + b.tangent * te];
                    for r in 0..b.tangent {
                        let mut acc = 0.0;
                        for q in 0..te {
                            acc += y[r * te + q] * gradient[eo + q];
                        }
                        out[r] += acc;
                    }
                }
            });
        true
    }

    /// `δe = V⁻¹(−g_e − Σ_c W_ceᵀ δc)` for every eliminated block, given `δc` in
    /// `step[..num_reduced]`; writes `step[num_reduced..]`.
    pub(crate) fn back_substitute(&self, layout: &Layout, gradient: &[f64], step: &mut [f64]) {
        let (reduced, eliminated) = step.split_at_mut(layout.num_reduced);
        let eliminated = SharedMut::new(eliminated);
        let reduced: &[f64] = reduced;
        let nr = layout.num_reduced;
        self.eliminated_blocks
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
                    let wb = &self.w_values[self.w_offset[w]..self.w_offset[w] + cb.tangent * te];
                    let dc = &reduced[cb.tangent_offset..cb.tangent_offset + cb.tangent];
                    // rhs −= Wᵀ δc
                    for (r, row) in wb.chunks_exact(te).enumerate() {
                        for q in 0..te {
                            rhs[q] -= row[q] * dc[r];
                        }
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

/// Largest tangent size of an eliminated block (points: 3); checked by the layout.
pub(crate) const MAX_ELIMINATED_TANGENT: usize = 16;
