//! The reduced camera system `S δc = rhs`, solved by faer's Cholesky.
//!
//! * Dense: `S` copied into an n × n column-major matrix, `cholesky_in_place` (lower).
//! * Sparse: `S`'s lower triangle as a CSC matrix whose pattern (every diagonal entry
//!   included, so damping never changes it) is fixed for the solve. The symbolic analysis —
//!   AMD fill-reducing ordering, elimination tree, supernodes — is computed once in
//!   [`ReducedSolver::new`]; every iteration only refills the values and calls
//!   `factorize_numeric_llt` into a preallocated factor buffer.
//!
//! Both run sequentially (`Par::Seq`): the reduced systems of bundle adjustment have small
//! supernodes, and a sequential factorisation is deterministic.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Mat, MatMut, Par, Side, Spec};

use super::layout::Layout;
use super::schur::Schur;
use crate::error::BaError;
use crate::options::LinearSolverType;

pub(crate) struct DenseSolver {
    matrix: Mat<f64>,
    /// For each S value (in `Schur::s_values` order): its (row, col) in the dense matrix, or
    /// skipped when above the diagonal.
    map: Vec<(usize, usize)>,
    mem: MemBuffer,
}

pub(crate) struct SparseSolver {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
    /// For each CSC value: its index in `Schur::s_values`.
    map: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    mem: MemBuffer,
}

pub(crate) enum ReducedSolver {
    Dense(DenseSolver),
    Sparse(Box<SparseSolver>),
}

/// Why the reduced system could not be factorised: a step to reject (raise the damping).
#[derive(Debug, Clone, Copy)]
pub(crate) struct NotPositiveDefinite;

/// Calls `f(value_index, row, col)` for every entry of the lower triangle of `S`, in
/// column-major order (blocks are stored sorted by (col, row)).
pub(crate) fn for_each_lower_entry(
    layout: &Layout,
    schur: &Schur,
    mut f: impl FnMut(usize, usize, usize),
) {
    let off = |c: usize| {
        let b = &layout.blocks[layout.reduced_blocks[c]];
        (b.tangent_offset, b.tangent)
    };
    // Group blocks by block column; within a scalar column, rows ascend over the blocks.
    let blocks = &schur.s_blocks;
    let mut k = 0;
    while k < blocks.len() {
        let col = blocks[k].col;
        let mut end = k;
        while end < blocks.len() && blocks[end].col == col {
            end += 1;
        }
        let (co, tc) = off(col);
        for j in 0..tc {
            for sb in &blocks[k..end] {
                let (ro, tr) = off(sb.row);
                let start = if sb.row == sb.col { j } else { 0 };
                for i in start..tr {
                    f(sb.offset + i * tc + j, ro + i, co + j);
                }
            }
        }
        k = end;
    }
}

impl ReducedSolver {
    pub(crate) fn new(
        kind: LinearSolverType,
        layout: &Layout,
        schur: &Schur,
    ) -> Result<Self, BaError> {
        let n = layout.num_reduced;
        match kind {
            LinearSolverType::DenseSchur | LinearSolverType::Auto => {
                let mut map = Vec::with_capacity(schur.s_values.len());
                map.resize(schur.s_values.len(), (usize::MAX, usize::MAX));
                for_each_lower_entry(layout, schur, |v, r, c| map[v] = (r, c));
                let req = StackReq::any_of(&[
                    llt::factor::cholesky_in_place_scratch::<f64>(n, Par::Seq, Spec::default()),
                    llt::solve::solve_in_place_scratch::<f64>(n, 1, Par::Seq),
                ]);
                Ok(Self::Dense(DenseSolver {
                    matrix: Mat::zeros(n, n),
                    map,
                    mem: MemBuffer::new(req),
                }))
            }
            LinearSolverType::SparseSchur => {
                let mut col_ptr = vec![0usize; n + 1];
                let mut row_idx = Vec::new();
                let mut map = Vec::new();
                for_each_lower_entry(layout, schur, |v, r, c| {
                    col_ptr[c + 1] += 1;
                    row_idx.push(r);
                    map.push(v);
                });
                for c in 0..n {
                    col_ptr[c + 1] += col_ptr[c];
                }
                let pattern = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
                let symbolic = factorize_symbolic_cholesky(
                    pattern,
                    Side::Lower,
                    SymmetricOrdering::Amd,
                    CholeskySymbolicParams::default(),
                )
                .map_err(|e| BaError::LinearSolver(format!("symbolic factorisation: {e:?}")))?;
                let req = StackReq::any_of(&[
                    symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Spec::default()),
                    symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
                ]);
                let l_values = vec![0.0; symbolic.len_val()];
                let values = vec![0.0; row_idx.len()];
                Ok(Self::Sparse(Box::new(SparseSolver {
                    n,
                    col_ptr,
                    row_idx,
                    values,
                    map,
                    symbolic,
                    l_values,
                    mem: MemBuffer::new(req),
                })))
            }
        }
    }

    pub(crate) fn kind(&self) -> LinearSolverType {
        match self {
            Self::Dense(_) => LinearSolverType::DenseSchur,
            Self::Sparse(_) => LinearSolverType::SparseSchur,
        }
    }

    /// Numeric Cholesky of the current `S`.
    pub(crate) fn factorize(&mut self, s_values: &[f64]) -> Result<(), NotPositiveDefinite> {
        match self {
            Self::Dense(d) => {
                // The previous factor filled entries outside S's pattern: clear them.
                d.matrix.fill(0.0);
                for (v, &(r, c)) in s_values.iter().zip(&d.map) {
                    if r != usize::MAX {
                        d.matrix[(r, c)] = *v;
                    }
                }
                let stack = MemStack::new(&mut d.mem);
                llt::factor::cholesky_in_place(
                    d.matrix.as_mut(),
                    Default::default(),
                    Par::Seq,
                    stack,
                    Spec::default(),
                )
                .map(|_| ())
                .map_err(|_| NotPositiveDefinite)
            }
            Self::Sparse(s) => {
                for (v, &k) in s.values.iter_mut().zip(&s.map) {
                    *v = s_values[k];
                }
                let a = SparseColMatRef::new(
                    SymbolicSparseColMatRef::new_checked(s.n, s.n, &s.col_ptr, None, &s.row_idx),
                    &s.values,
                );
                let stack = MemStack::new(&mut s.mem);
                s.symbolic
                    .factorize_numeric_llt(
                        &mut s.l_values,
                        a,
                        Side::Lower,
                        Default::default(),
                        Par::Seq,
                        stack,
                        Spec::default(),
                    )
                    .map(|_| ())
                    .map_err(|_| NotPositiveDefinite)
            }
        }
    }

    /// Solves `S x = rhs` in place with the last factorisation.
    pub(crate) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        match self {
            Self::Dense(d) => {
                let stack = MemStack::new(&mut d.mem);
                llt::solve::solve_in_place_with_conj(
                    d.matrix.as_ref(),
                    Conj::No,
                    rhs,
                    Par::Seq,
                    stack,
                );
            }
            Self::Sparse(s) => {
                let stack = MemStack::new(&mut s.mem);
                LltRef::new(&s.symbolic, &s.l_values).solve_in_place_with_conj(
                    Conj::No,
                    rhs,
                    Par::Seq,
                    stack,
                );
            }
        }
    }
}
