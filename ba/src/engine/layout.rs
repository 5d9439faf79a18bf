//! The flat layout the engine works on, built once per solve from a [`Problem`].
//!
//! * `x`: all blocks' ambient values, concatenated in block order.
//! * tangent vector (step, gradient, diagonal): the estimated blocks only — first the reduced
//!   blocks in block order (offsets `0..num_reduced`, the unknowns of the reduced system), then
//!   the eliminated blocks.
//! * residual vector: each residual block's `m` whitened values, in residual order.
//! * Jacobian storage: for each residual block, for each of its non-fixed blocks (a *slot*),
//!   the row-major `m × tangent` Jacobian, concatenated in residual order.
//! * chunks: fixed ranges of residual blocks, the unit of parallel evaluation and of every
//!   reduction over residuals, so sums never depend on the thread count.

use std::ops::Range;

use crate::error::BaError;
use crate::problem::{BlockState, Problem};

/// Largest tangent size of an eliminated block (points: 3): checked here when the layout is
/// built, so the Schur pass can work in stack buffers of this size.
pub(crate) const MAX_ELIMINATED_TANGENT: usize = 16;

/// Residual blocks per evaluation chunk.
const RESIDUALS_PER_CHUNK: usize = 256;

/// Marks a fixed block's missing tangent offset or a fixed slot's missing Jacobian.
pub(crate) const NONE: usize = usize::MAX;

pub(crate) struct BlockLayout {
    /// Start in `x`.
    pub offset: usize,
    pub ambient: usize,
    pub tangent: usize,
    pub state: BlockState,
    /// Start in tangent vectors; [`NONE`] for fixed blocks.
    pub tangent_offset: usize,
    pub euclidean: bool,
    /// Start of the `ambient × tangent` plus Jacobian in the plus-Jacobian buffer (non-Euclidean
    /// estimated blocks only).
    pub plus_jac_offset: usize,
}

pub(crate) struct ResidualLayout {
    pub m: usize,
    /// Start in the residual vector.
    pub r_offset: usize,
    /// This residual's slots.
    pub slots: Range<usize>,
    /// This residual's range in the Jacobian storage.
    pub jac: Range<usize>,
}

pub(crate) struct Slot {
    pub block: usize,
    pub residual: usize,
    /// Start of the `m × tangent` Jacobian; [`NONE`] when the block is fixed.
    pub jac_offset: usize,
}

pub(crate) struct Layout {
    pub blocks: Vec<BlockLayout>,
    pub residuals: Vec<ResidualLayout>,
    pub slots: Vec<Slot>,
    /// Slots of each block, in residual order (CSR: `block_slots[block_slot_ptr[b]..[b+1]]`).
    pub block_slot_ptr: Vec<usize>,
    pub block_slots: Vec<usize>,
    pub chunks: Vec<Range<usize>>,
    /// Block indices of the reduced blocks, in reduced order.
    pub reduced_blocks: Vec<usize>,
    /// Block indices of the eliminated blocks.
    pub eliminated_blocks: Vec<usize>,
    pub num_ambient: usize,
    pub num_tangent: usize,
    pub num_reduced: usize,
    pub num_residuals: usize,
    pub num_jacobian: usize,
    pub num_plus_jacobian: usize,
    pub max_ambient_jac_len: usize,
    pub max_m: usize,
}

impl Layout {
    pub(crate) fn new(problem: &Problem) -> Result<Self, BaError> {
        let mut blocks = Vec::with_capacity(problem.blocks.len());
        let mut offset = 0;
        for b in &problem.blocks {
            blocks.push(BlockLayout {
                offset,
                ambient: b.manifold.ambient_size(),
                tangent: b.manifold.tangent_size(),
                state: b.state,
                tangent_offset: NONE,
                euclidean: b.manifold.is_euclidean(),
                plus_jac_offset: NONE,
            });
            offset += b.values.len();
        }
        let num_ambient = offset;
        for (i, b) in blocks.iter().enumerate() {
            if b.state == BlockState::Eliminated && b.tangent > MAX_ELIMINATED_TANGENT {
                return Err(BaError::ParameterBlock {
                    block: i,
                    message: format!(
                        "an eliminated block may have at most {MAX_ELIMINATED_TANGENT} degrees of \
                         freedom, this one has {}",
                        b.tangent
                    ),
                });
            }
        }

        let mut tangent = 0;
        let mut reduced_blocks = Vec::new();
        for (i, b) in blocks.iter_mut().enumerate() {
            if b.state == BlockState::Free {
                b.tangent_offset = tangent;
                tangent += b.tangent;
                reduced_blocks.push(i);
            }
        }
        let num_reduced = tangent;
        let mut eliminated_blocks = Vec::new();
        for (i, b) in blocks.iter_mut().enumerate() {
            if b.state == BlockState::Eliminated {
                b.tangent_offset = tangent;
                tangent += b.tangent;
                eliminated_blocks.push(i);
            }
        }
        let mut plus = 0;
        for b in blocks.iter_mut() {
            if b.state != BlockState::Fixed && !b.euclidean {
                b.plus_jac_offset = plus;
                plus += b.ambient * b.tangent;
            }
        }

        let mut residuals = Vec::with_capacity(problem.residuals.len());
        let mut slots = Vec::new();
        let (mut r_offset, mut jac_offset) = (0, 0);
        let (mut max_ambient_jac_len, mut max_m) = (0, 0);
        for (ri, rb) in problem.residuals.iter().enumerate() {
            let m = rb.residual.num_residuals();
            let slot_start = slots.len();
            let jac_start = jac_offset;
            let mut ambient_jac_len = 0;
            let mut eliminated = 0;
            for id in &rb.blocks {
                let b = &blocks[id.0];
                let slot_jac = if b.state == BlockState::Fixed {
                    NONE
                } else {
                    let o = jac_offset;
                    jac_offset += m * b.tangent;
                    ambient_jac_len += m * b.ambient;
                    o
                };
                if b.state == BlockState::Eliminated {
                    eliminated += 1;
                }
                slots.push(Slot {
                    block: id.0,
                    residual: ri,
                    jac_offset: slot_jac,
                });
            }
            if eliminated > 1 {
                return Err(BaError::ResidualBlock {
                    residual: ri,
                    message: format!(
                        "touches {eliminated} eliminated blocks; at most one may be eliminated \
                         (the eliminated blocks must be independent)"
                    ),
                });
            }
            residuals.push(ResidualLayout {
                m,
                r_offset,
                slots: slot_start..slots.len(),
                jac: jac_start..jac_offset,
            });
            r_offset += m;
            max_ambient_jac_len = max_ambient_jac_len.max(ambient_jac_len);
            max_m = max_m.max(m);
        }

        // Block → slots, in residual order (a counting sort keeps that order).
        let mut block_slot_ptr = vec![0usize; blocks.len() + 1];
        for s in &slots {
            block_slot_ptr[s.block + 1] += 1;
        }
        for i in 0..blocks.len() {
            block_slot_ptr[i + 1] += block_slot_ptr[i];
        }
        let mut fill = block_slot_ptr.clone();
        let mut block_slots = vec![0usize; slots.len()];
        for (si, s) in slots.iter().enumerate() {
            block_slots[fill[s.block]] = si;
            fill[s.block] += 1;
        }

        let n = residuals.len();
        let chunks = (0..n.div_ceil(RESIDUALS_PER_CHUNK))
            .map(|c| c * RESIDUALS_PER_CHUNK..((c + 1) * RESIDUALS_PER_CHUNK).min(n))
            .collect();

        Ok(Self {
            blocks,
            residuals,
            slots,
            block_slot_ptr,
            block_slots,
            chunks,
            reduced_blocks,
            eliminated_blocks,
            num_ambient,
            num_tangent: tangent,
            num_reduced,
            num_residuals: r_offset,
            num_jacobian: jac_offset,
            num_plus_jacobian: plus,
            max_ambient_jac_len,
            max_m,
        })
    }

    pub(crate) fn slots_of_block(&self, block: usize) -> &[usize] {
        &self.block_slots[self.block_slot_ptr[block]..self.block_slot_ptr[block + 1]]
    }

    /// The residual-vector range of a chunk.
    pub(crate) fn chunk_residual_range(&self, chunk: &Range<usize>) -> Range<usize> {
        let start = self.residuals[chunk.start].r_offset;
        let last = &self.residuals[chunk.end - 1];
        start..last.r_offset + last.m
    }

    /// The Jacobian-storage range of a chunk.
    pub(crate) fn chunk_jacobian_range(&self, chunk: &Range<usize>) -> Range<usize> {
        self.residuals[chunk.start].jac.start..self.residuals[chunk.end - 1].jac.end
    }
}
