//! Parallel evaluation of residuals, Jacobians, gradient and diagonal.
//!
//! For residual block i with square-root information `W` and loss ρ, at the point x:
//!
//! ```text
//! r̃ = W r(x),   J̃_k = W (∂r/∂x_k) P_k(x)        (P_k: plus Jacobian of block k)
//! cost_i = ½ ρ(|r̃|²)
//! stored residual = √ρ′/(1 − α) r̃,  stored Jacobian = √ρ′ (I − α r̃r̃ᵀ/|r̃|²) J̃   (Triggs)
//! ```
//!
//! so that the Gauss–Newton model of the robust cost is the plain least-squares one on the
//! stored values (as Ceres's `Corrector`). Work is split into the fixed chunks of the layout;
//! each chunk owns its scratch and its partial sums, and the partial sums are added in chunk
//! order, so every result is independent of the number of threads.

use rayon::prelude::*;

use super::layout::{Layout, NONE};
use super::scratch::{ChunkScratch, Failure};
use super::shared::SharedMut;
use super::small::{add_atv, add_av};
use super::Engine;
use crate::error::EvalError;
use crate::loss::{Corrector, RobustLoss};
use crate::problem::{BlockState, Problem};
use crate::residual::MAX_BLOCKS_PER_RESIDUAL;

/// Evaluates residual block `ri` at `x`: writes the stored residual into `r` and, when `jac`
/// is given, the stored slot Jacobians (the residual's range of the Jacobian storage).
/// Returns the block's cost ½ρ(|W r|²).
#[allow(clippy::too_many_arguments)]
fn evaluate_block(
    problem: &Problem,
    layout: &Layout,
    ri: usize,
    x: &[f64],
    plus_jacobian: &[f64],
    r: &mut [f64],
    mut jac: Option<&mut [f64]>,
    ambient_jacobian: &mut [f64],
    tmp: &mut [f64],
) -> Result<f64, EvalError> {
    let rl = &layout.residuals[ri];
    let rb = &problem.residuals[ri];
    let m = rl.m;
    let slots = &layout.slots[rl.slots.clone()];
    let mut params: [&[f64]; MAX_BLOCKS_PER_RESIDUAL] = [&[]; MAX_BLOCKS_PER_RESIDUAL];
    for (k, s) in slots.iter().enumerate() {
        let b = &layout.blocks[s.block];
        params[k] = &x[b.offset..b.offset + b.ambient];
    }
    let params = &params[..slots.len()];

    match jac.as_deref_mut() {
        None => rb.residual.evaluate(params, r, None)?,
        Some(jac) => {
            {
                let mut outs: [Option<&mut [f64]>; MAX_BLOCKS_PER_RESIDUAL] = Default::default();
                let mut rest_final: &mut [f64] = &mut *jac;
                let mut rest_ambient: &mut [f64] = &mut *ambient_jacobian;
                for (k, s) in slots.iter().enumerate() {
                    if s.jac_offset == NONE {
                        continue;
                    }
                    let b = &layout.blocks[s.block];
                    let (head, tail) = std::mem::take(&mut rest_final).split_at_mut(m * b.tangent);
                    rest_final = tail;
                    if b.euclidean {
                        outs[k] = Some(head);
                    } else {
                        let (a, t) = std::mem::take(&mut rest_ambient).split_at_mut(m * b.ambient);
                        rest_ambient = t;
                        outs[k] = Some(a);
                    }
                }
                rb.residual
                    .evaluate(params, r, Some(&mut outs[..slots.len()]))?;
            }
            // Project the ambient Jacobians onto the tangent spaces: J P (m×a · a×t).
            let (mut fo, mut ao) = (0, 0);
            for s in slots {
                if s.jac_offset == NONE {
                    continue;
                }
                let b = &layout.blocks[s.block];
                if !b.euclidean {
                    let a = &ambient_jacobian[ao..ao + m * b.ambient];
                    let p = &plus_jacobian
                        [b.plus_jac_offset..b.plus_jac_offset + b.ambient * b.tangent];
                    let out = &mut jac[fo..fo + m * b.tangent];
                    for i in 0..m {
                        for c in 0..b.tangent {
                            let mut v = 0.0;
                            for k in 0..b.ambient {
                                v += a[i * b.ambient + k] * p[k * b.tangent + c];
                            }
                            out[i * b.tangent + c] = v;
                        }
                    }
                    ao += m * b.ambient;
                }
                fo += m * b.tangent;
            }
            if !jac.iter().all(|v| v.is_finite()) {
                return Err(EvalError::new("the Jacobian is not finite"));
            }
        }
    }
    if !r.iter().all(|v| v.is_finite()) {
        return Err(EvalError::new("the residual is not finite"));
    }

    if let Some(w) = &rb.sqrt_information {
        // r ← W r; J ← W J for the whole residual (slot Jacobians are m-row blocks, so
        // W acts on each of them).
        let t = &mut tmp[..m];
        t.fill(0.0);
        add_av(w, m, m, r, t);
        r.copy_from_slice(t);
        if let Some(jac) = jac.as_deref_mut() {
            let mut fo = 0;
            for s in slots {
                if s.jac_offset == NONE {
                    continue;
                }
                let n = layout.blocks[s.block].tangent;
                let j = &mut jac[fo..fo + m * n];
                let t = &mut tmp[..m * n];
                t.fill(0.0);
                for i in 0..m {
                    for k in 0..m {
                        let wik = w[i * m + k];
                        if wik != 0.0 {
                            for c in 0..n {
                                t[i * n + c] += wik * j[k * n + c];
                            }
                        }
                    }
                }
                j.copy_from_slice(t);
                fo += m * n;
            }
        }
    }

    let s: f64 = r.iter().map(|v| v * v).sum();
    if let RobustLoss::Trivial = rb.loss {
        return Ok(0.5 * s);
    }
    let rho = rb.loss.evaluate(s);
    let corrector = Corrector::new(s, rho);
    if let Some(jac) = jac {
        let mut fo = 0;
        for sl in slots {
            if sl.jac_offset == NONE {
                continue;
            }
            let n = layout.blocks[sl.block].tangent;
            corrector.correct_jacobian(r, &mut jac[fo..fo + m * n], n);
            fo += m * n;
        }
    }
    corrector.correct_residuals(r);
    Ok(0.5 * rho[0])
}

/// `d[c] += Σ_rows J[row][c]²` for a row-major `J` with `n` columns.
fn add_column_squares(j: &[f64], n: usize, d: &mut [f64]) {
    for row in j.chunks_exact(n) {
        for (dc, v) in d.iter_mut().zip(row) {
            *dc += v * v;
        }
    }
}

/// Records the lowest-index failure of a chunk.
fn record(failure: &mut Option<Failure>, ri: usize, e: EvalError) {
    if failure.is_none() {
        *failure = Some((ri, e));
    }
}

/// The failure of the lowest residual index over all chunks, if any.
fn first_failure(scratch: &mut [ChunkScratch]) -> Option<Failure> {
    scratch.iter_mut().find_map(|c| c.failure.take())
}

impl Engine<'_> {
    /// Cost ½Σρ at `x_candidate` (residuals not stored). `Err` names the first residual block
    /// that cannot be evaluated there.
    pub(crate) fn candidate_cost(&mut self) -> Result<f64, Failure> {
        let (problem, layout) = (self.problem, &self.layout);
        let (x, plus) = (&self.x_candidate, &self.plus_jacobian);
        self.chunk_scratch
            .par_iter_mut()
            .zip(layout.chunks.par_iter())
            .for_each(|(cs, chunk)| {
                cs.cost = 0.0;
                cs.failure = None;
                for ri in chunk.clone() {
                    let m = layout.residuals[ri].m;
                    let r = &mut cs.residual[..m];
                    match evaluate_block(
                        problem,
                        layout,
                        ri,
                        x,
                        plus,
                        r,
                        None,
                        &mut cs.ambient_jacobian,
                        &mut cs.tmp,
                    ) {
                        Ok(c) => cs.cost += c,
                        Err(e) => {
                            record(&mut cs.failure, ri, e);
                            return;
                        }
                    }
                }
            });
        if let Some(f) = first_failure(&mut self.chunk_scratch) {
            return Err(f);
        }
        Ok(self.chunk_scratch.iter().map(|c| c.cost).sum())
    }

    /// Evaluates residuals, Jacobians, gradient `g = Jᵀr` and `diag(JᵀJ)` at `x`; returns the
    /// cost.
    pub fn linearize(&mut self) -> Result<f64, Failure> {
        let (problem, layout) = (self.problem, &self.layout);
        // Plus Jacobians of the non-Euclidean estimated blocks.
        for (b, pb) in layout.blocks.iter().zip(&problem.blocks) {
            if b.plus_jac_offset != NONE {
                pb.manifold.plus_jacobian(
                    &self.x[b.offset..b.offset + b.ambient],
                    &mut self.plus_jacobian
                        [b.plus_jac_offset..b.plus_jac_offset + b.ambient * b.tangent],
                );
            }
        }
        let (x, plus) = (&self.x, &self.plus_jacobian);
        let residuals = SharedMut::new(&mut self.residuals);
        let jacobian = SharedMut::new(&mut self.jacobian);
        self.chunk_scratch
            .par_iter_mut()
            .zip(layout.chunks.par_iter())
            .for_each(|(cs, chunk)| {
                cs.cost = 0.0;
                cs.failure = None;
                // SAFETY: chunks cover disjoint residual and Jacobian ranges.
                let r_all = unsafe { residuals.range(layout.chunk_residual_range(chunk)) };
                let j_all = unsafe { jacobian.range(layout.chunk_jacobian_range(chunk)) };
                let (r0, j0) = (
                    layout.residuals[chunk.start].r_offset,
                    layout.residuals[chunk.start].jac.start,
                );
                for ri in chunk.clone() {
                    let rl = &layout.residuals[ri];
                    let r = &mut r_all[rl.r_offset - r0..rl.r_offset - r0 + rl.m];
                    let j = &mut j_all[rl.jac.start - j0..rl.jac.end - j0];
                    match evaluate_block(
                        problem,
                        layout,
                        ri,
                        x,
                        plus,
                        r,
                        Some(j),
                        &mut cs.ambient_jacobian,
                        &mut cs.tmp,
                    ) {
                        Ok(c) => cs.cost += c,
                        Err(e) => {
                            record(&mut cs.failure, ri, e);
                            return;
                        }
                    }
                }
            });
        if let Some(f) = first_failure(&mut self.chunk_scratch) {
            return Err(f);
        }
        let cost = self.chunk_scratch.iter().map(|c| c.cost).sum();

        if !self.scale_ready {
            self.compute_scale();
        }
        self.scale_jacobian();

        // g̃ and diag(J̃ᵀJ̃), one task per estimated block over its slots in residual order.
        let layout = &self.layout;
        let (r, j) = (&self.residuals, &self.jacobian);
        let gradient = SharedMut::new(&mut self.gradient);
        let diagonal = SharedMut::new(&mut self.jtj_diagonal);
        layout
            .reduced_blocks
            .par_iter()
            .chain(layout.eliminated_blocks.par_iter())
            .for_each(|&bi| {
                let b = &layout.blocks[bi];
                let range = b.tangent_offset..b.tangent_offset + b.tangent;
                // SAFETY: estimated blocks have disjoint tangent ranges.
                let g = unsafe { gradient.range(range.clone()) };
                let d = unsafe { diagonal.range(range) };
                g.fill(0.0);
                d.fill(0.0);
                for &si in layout.slots_of_block(bi) {
                    let s = &layout.slots[si];
                    let rl = &layout.residuals[s.residual];
                    let js = &j[s.jac_offset..s.jac_offset + rl.m * b.tangent];
                    add_atv(js, rl.m, b.tangent, &r[rl.r_offset..rl.r_offset + rl.m], g);
                    add_column_squares(js, b.tangent, d);
                }
            });
        Ok(cost)
    }

    /// `s = 1/(1 + √diag(JᵀJ))` of the unscaled Jacobian (first linearisation only).
    fn compute_scale(&mut self) {
        let layout = &self.layout;
        let j = &self.jacobian;
        let scale = SharedMut::new(&mut self.scale);
        layout
            .reduced_blocks
            .par_iter()
            .chain(layout.eliminated_blocks.par_iter())
            .for_each(|&bi| {
                let b = &layout.blocks[bi];
                // SAFETY: estimated blocks have disjoint tangent ranges.
                let sc = unsafe { scale.range(b.tangent_offset..b.tangent_offset + b.tangent) };
                sc.fill(0.0);
                for &si in layout.slots_of_block(bi) {
                    let s = &layout.slots[si];
                    let m = layout.residuals[s.residual].m;
                    add_column_squares(
                        &j[s.jac_offset..s.jac_offset + m * b.tangent],
                        b.tangent,
                        sc,
                    );
                }
                for v in sc.iter_mut() {
                    *v = 1.0 / (1.0 + v.sqrt());
                }
            });
        self.scale_ready = true;
    }

    /// `J̃ = J diag(s)`, chunk by chunk.
    fn scale_jacobian(&mut self) {
        let layout = &self.layout;
        let scale = &self.scale;
        let jacobian = SharedMut::new(&mut self.jacobian);
        layout.chunks.par_iter().for_each(|chunk| {
            let jr = layout.chunk_jacobian_range(chunk);
            let j0 = jr.start;
            // SAFETY: chunks cover disjoint Jacobian ranges.
            let j_all = unsafe { jacobian.range(jr) };
            for ri in chunk.clone() {
                let rl = &layout.residuals[ri];
                for s in &layout.slots[rl.slots.clone()] {
                    if s.jac_offset == NONE {
                        continue;
                    }
                    let b = &layout.blocks[s.block];
                    let sc = &scale[b.tangent_offset..b.tangent_offset + b.tangent];
                    let js = &mut j_all[s.jac_offset - j0..s.jac_offset - j0 + rl.m * b.tangent];
                    for row in js.chunks_exact_mut(b.tangent) {
                        for (v, f) in row.iter_mut().zip(sc) {
                            *v *= f;
                        }
                    }
                }
            }
        });
    }

    /// `max_i |x_i − (x ⊞ −g)_i|` with the unscaled `g = g̃ / s` (Ceres's gradient max norm;
    /// `max|g|` on Euclidean blocks).
    pub(crate) fn gradient_max_norm(&mut self) -> f64 {
        let layout = &self.layout;
        let mut norm: f64 = 0.0;
        for (bi, b) in layout.blocks.iter().enumerate() {
            if b.state == BlockState::Fixed {
                continue;
            }
            let range = b.tangent_offset..b.tangent_offset + b.tangent;
            let (g, sc) = (&self.gradient[range.clone()], &self.scale[range]);
            if b.euclidean {
                norm = g
                    .iter()
                    .zip(sc)
                    .fold(norm, |n, (v, s)| n.max((v / s).abs()));
                continue;
            }
            let (neg, out) = self.block_scratch.split_at_mut(b.ambient.max(b.tangent));
            for ((n, v), s) in neg.iter_mut().zip(g).zip(sc) {
                *n = -v / s;
            }
            let xb = &self.x[b.offset..b.offset + b.ambient];
            self.problem.blocks[bi]
                .manifold
                .plus(xb, &neg[..b.tangent], &mut out[..b.ambient]);
            for (a, o) in xb.iter().zip(&out[..b.ambient]) {
                norm = norm.max((a - o).abs());
            }
        }
        norm
    }

    /// The decrease of the Gauss–Newton model for the step: `−(rᵀJδ + ½|Jδ|²)`.
    pub(crate) fn model_cost_change(&mut self) -> f64 {
        let layout = &self.layout;
        let (r, j, step) = (&self.residuals, &self.jacobian, &self.step);
        self.chunk_scratch
            .par_iter_mut()
            .zip(layout.chunks.par_iter())
            .for_each(|(cs, chunk)| {
                let mut acc = [0.0; 2];
                for ri in chunk.clone() {
                    let rl = &layout.residuals[ri];
                    let jd = &mut cs.residual[..rl.m];
                    jd.fill(0.0);
                    for s in &layout.slots[rl.slots.clone()] {
                        if s.jac_offset == NONE {
                            continue;
                        }
                        let b = &layout.blocks[s.block];
                        let js = &j[s.jac_offset..s.jac_offset + rl.m * b.tangent];
                        let d = &step[b.tangent_offset..b.tangent_offset + b.tangent];
                        add_av(js, rl.m, b.tangent, d, jd);
                    }
                    for (jdv, rv) in jd.iter().zip(&r[rl.r_offset..rl.r_offset + rl.m]) {
                        acc[0] += rv * jdv;
                        acc[1] += jdv * jdv;
                    }
                }
                cs.model = acc;
            });
        let (mut rjd, mut jd2) = (0.0, 0.0);
        for cs in &self.chunk_scratch {
            rjd += cs.model[0];
            jd2 += cs.model[1];
        }
        -(rjd + 0.5 * jd2)
    }

    /// `x_candidate = x ⊞ (s ∘ δ̃)` and returns `|x_candidate − x|` (ambient 2-norm).
    pub(crate) fn form_candidate(&mut self) -> f64 {
        let layout = &self.layout;
        let mut norm2 = 0.0;
        for (bi, b) in layout.blocks.iter().enumerate() {
            let range = b.offset..b.offset + b.ambient;
            if b.state == BlockState::Fixed {
                self.x_candidate[range.clone()].copy_from_slice(&self.x[range]);
                continue;
            }
            let tr = b.tangent_offset..b.tangent_offset + b.tangent;
            let d = &mut self.block_scratch[..b.tangent];
            for ((o, v), s) in d
                .iter_mut()
                .zip(&self.step[tr.clone()])
                .zip(&self.scale[tr])
            {
                *o = v * s;
            }
            self.problem.blocks[bi].manifold.plus(
                &self.x[range.clone()],
                d,
                &mut self.x_candidate[range.clone()],
            );
            for (a, c) in self.x[range.clone()].iter().zip(&self.x_candidate[range]) {
                norm2 += (c - a) * (c - a);
            }
        }
        norm2.sqrt()
    }

    /// `|x|` (ambient 2-norm).
    pub(crate) fn x_norm(&self) -> f64 {
        self.x.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    /// Makes the candidate the current point.
    pub(crate) fn accept_candidate(&mut self) {
        std::mem::swap(&mut self.x, &mut self.x_candidate);
    }

    /// Cost ½Σρ of each observation group at `x` (once per solve, for the summary).
    pub(crate) fn group_costs(&mut self, num_groups: usize) -> Result<Vec<f64>, Failure> {
        let mut costs = vec![0.0; num_groups];
        let cs = &mut self.chunk_scratch[0];
        for ri in 0..self.layout.residuals.len() {
            let m = self.layout.residuals[ri].m;
            let c = evaluate_block(
                self.problem,
                &self.layout,
                ri,
                &self.x,
                &self.plus_jacobian,
                &mut cs.residual[..m],
                None,
                &mut cs.ambient_jacobian,
                &mut cs.tmp,
            )
            .map_err(|e| (ri, e))?;
            costs[self.problem.residuals[ri].group.index()] += c;
        }
        Ok(costs)
    }
}
