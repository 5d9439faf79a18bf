//! [`covariance`]: the cofactor matrix `Q = (JᵀWᵀWJ)⁻¹` of the estimated parameters at their
//! current values, as the blocks a report needs.
//!
//! `Q` is computed through the Schur complement without damping: the reduced (camera) part is
//! `S⁻¹` (all of it, by n solves with the Cholesky factor), the eliminated (point) blocks are
//! `V⁻¹ + V⁻¹Wᵀ S⁻¹ W V⁻¹`. The covariance of the estimates is `σ0² Q`; σ0 is the caller's
//! (a posteriori, `σ0² = 2·cost / redundancy`). Blocks are in the tangent space: for a
//! rotation, 3 × 3 in rad² about the axes of the right perturbation; for a [`crate::Subset`]
//! block, only its free components.

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use crate::engine::Engine;
use crate::error::BaError;
use crate::options::LinearSolverType;
use crate::problem::{BlockId, BlockState, Problem};

/// Cofactor blocks of the estimated parameters (see the module doc).
#[derive(Debug, Clone)]
pub struct Covariance {
    /// Column-major `n × n` cofactor of the reduced (free) blocks.
    reduced: Vec<f64>,
    n: usize,
    /// Free block → (offset, size) in `reduced`.
    reduced_index: BTreeMap<BlockId, (usize, usize)>,
    /// Eliminated block → its row-major `t × t` cofactor.
    eliminated: BTreeMap<BlockId, DMatrix<f64>>,
    /// (eliminated block, reduced block observing it) → their cross cofactor (rows of the
    /// eliminated block); filled by [`covariance_with_cross`] only.
    eliminated_cross: BTreeMap<(BlockId, BlockId), DMatrix<f64>>,
}

impl Covariance {
    /// The cofactor block of one estimated parameter block, `None` for fixed blocks.
    pub fn block(&self, id: BlockId) -> Option<DMatrix<f64>> {
        if let Some(m) = self.eliminated.get(&id) {
            return Some(m.clone());
        }
        self.cross(id, id)
    }

    /// The cofactor between any two estimated blocks (rows of `a`, columns of `b`): two free
    /// blocks, an eliminated block with itself, or — after [`covariance_with_cross`] — an
    /// eliminated block and a free block observing it. `None` when not available (a fixed
    /// block, two different eliminated blocks, a cross block that was not computed).
    pub fn pair(&self, a: BlockId, b: BlockId) -> Option<DMatrix<f64>> {
        if a == b {
            return self.block(a);
        }
        if let Some(m) = self.eliminated_cross.get(&(a, b)) {
            return Some(m.clone());
        }
        if let Some(m) = self.eliminated_cross.get(&(b, a)) {
            return Some(m.transpose());
        }
        self.cross(a, b)
    }

    /// The cross cofactor between two free blocks (rows of `a`, columns of `b`).
    pub fn cross(&self, a: BlockId, b: BlockId) -> Option<DMatrix<f64>> {
        let &(oa, ta) = self.reduced_index.get(&a)?;
        let &(ob, tb) = self.reduced_index.get(&b)?;
        Some(DMatrix::from_fn(ta, tb, |i, j| {
            self.reduced[(ob + j) * self.n + oa + i]
        }))
    }
}

/// The cofactor matrix of `problem`'s estimated blocks at their current values. Fails with
/// [`BaError::RankDeficient`] when the normal equations are singular (a datum defect or
/// parameters the observations do not determine).
pub fn covariance(problem: &Problem) -> Result<Covariance, BaError> {
    covariance_of(problem, false)
}

/// [`covariance`] with the cross cofactors of every eliminated block and the free blocks that
/// observe it (`Q_ec = −Σ_j Y_j Q_{c_j c}`, `Y_j = V⁻¹W_jᵀ`), as the redundancy numbers need
/// them ([`crate::reliability`]); costs one `te × t_c` block per observing pair.
pub fn covariance_with_cross(problem: &Problem) -> Result<Covariance, BaError> {
    covariance_of(problem, true)
}

fn covariance_of(problem: &Problem, with_cross: bool) -> Result<Covariance, BaError> {
    let mut engine = Engine::new(problem, LinearSolverType::DenseSchur, usize::MAX)?;
    engine
        .linearize()
        .map_err(|(residual, source)| BaError::InitialEvaluation { residual, source })?;
    engine.damping.fill(0.0);
    if !engine.reduce() {
        return Err(BaError::RankDeficient(
            "an eliminated block (object point) is not determined by its observations".into(),
        ));
    }
    check_determinability(problem, &engine)?;
    if !engine.factorize() {
        return Err(BaError::RankDeficient(
            "the reduced normal matrix is singular: datum defect or parameters that the \
             observations do not determine"
                .into(),
        ));
    }
    let layout = &engine.layout;
    let n = layout.num_reduced;
    let mut reduced = vec![0.0; n * n];
    let mut column = vec![0.0; n];
    for j in 0..n {
        column.fill(0.0);
        column[j] = 1.0;
        engine.linear.solve_in_place(&mut column);
        reduced[j * n..(j + 1) * n].copy_from_slice(&column);
    }
    let mut eliminated = BTreeMap::new();
    let mut eliminated_cross = BTreeMap::new();
    let mut buf = vec![0.0; crate::engine::schur::MAX_ELIMINATED_TANGENT.pow(2)];
    for (k, &bi) in layout.eliminated_blocks.iter().enumerate() {
        let b = &layout.blocks[bi];
        engine
            .schur
            .eliminated_covariance(layout, k, &reduced, &mut buf);
        let s = &engine.scale[b.tangent_offset..b.tangent_offset + b.tangent];
        let t = b.tangent;
        eliminated.insert(
            BlockId(bi),
            DMatrix::from_fn(t, t, |i, j| buf[i * t + j] * s[i] * s[j]),
        );
        if with_cross {
            for (cb, m) in engine.schur.eliminated_cross(layout, k, &reduced) {
                let c = &layout.blocks[cb];
                let sc = &engine.scale[c.tangent_offset..c.tangent_offset + c.tangent];
                eliminated_cross.insert(
                    (BlockId(bi), BlockId(cb)),
                    DMatrix::from_fn(t, c.tangent, |i, j| m[i * c.tangent + j] * s[i] * sc[j]),
                );
            }
        }
    }
    // Undo the Jacobi scaling: Q = diag(s) Q̃ diag(s).
    let scale = &engine.scale[..n];
    for j in 0..n {
        for i in 0..n {
            reduced[j * n + i] *= scale[i] * scale[j];
        }
    }
    let reduced_index = layout
        .blocks
        .iter()
        .enumerate()
        .filter(|(_, b)| b.state == BlockState::Free)
        .map(|(i, b)| (BlockId(i), (b.tangent_offset, b.tangent)))
        .collect();
    Ok(Covariance {
        reduced,
        n,
        reduced_index,
        eliminated,
        eliminated_cross,
    })
}

/// Largest reduced system analysed by eigenvalues (O(n³)); larger ones rely on the Cholesky.
const MAX_EIGEN_SIZE: usize = 3000;
/// Relative eigenvalue (of the Jacobi-scaled normal matrix) below which a direction counts as
/// not determined: a condition number above 1e12. (Exact defects show ~1e-16; observations of
/// very different precision — a 10 µm scale bar beside 0.5 µm image points — reach 1e-11
/// without being degenerate.)
const RANK_TOLERANCE: f64 = 1e-12;

/// Fails naming the parameters of every (nearly) singular direction of the reduced normal
/// matrix `S` (Jacobi-scaled, so the threshold is relative to well-scaled unknowns).
fn check_determinability(problem: &Problem, engine: &Engine) -> Result<(), BaError> {
    let layout = &engine.layout;
    let n = layout.num_reduced;
    if n == 0 || n > MAX_EIGEN_SIZE {
        return Ok(());
    }
    let mut s = DMatrix::zeros(n, n);
    crate::engine::linear::for_each_lower_entry(layout, &engine.schur, |v, r, c| {
        s[(r, c)] = engine.schur.s_values[v];
        s[(c, r)] = engine.schur.s_values[v];
    });
    let eigen = s.symmetric_eigen();
    let lmax = eigen.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut directions = Vec::new();
    for (k, &l) in eigen.eigenvalues.iter().enumerate() {
        if l > RANK_TOLERANCE * lmax {
            continue;
        }
        let v = eigen.eigenvectors.column(k);
        let mut parts: Vec<(f64, usize)> = v
            .iter()
            .enumerate()
            .filter(|(_, x)| x.abs() > 0.2)
            .map(|(i, x)| (x.abs(), i))
            .collect();
        parts.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let names: Vec<String> = parts
            .iter()
            .map(|&(_, i)| {
                let (bi, b) = layout
                    .reduced_blocks
                    .iter()
                    .map(|&bi| (bi, &layout.blocks[bi]))
                    .find(|(_, b)| (b.tangent_offset..b.tangent_offset + b.tangent).contains(&i))
                    .expect("every reduced index belongs to a block");
                problem.tangent_name(BlockId(bi), i - b.tangent_offset)
            })
            .collect();
        directions.push(format!(
            "{{{}}} (relative eigenvalue {:.1e})",
            names.join(", "),
            l / lmax
        ));
    }
    if directions.is_empty() {
        return Ok(());
    }
    Err(BaError::RankDeficient(format!(
        "{} direction(s) of the normal equations are not determined by the observations \
         (condition > {:.0e}); the parameters involved: {}",
        directions.len(),
        1.0 / RANK_TOLERANCE,
        directions.join("; ")
    )))
}

/// Tangent offset and size of each estimated block in a dense parameter vector.
pub type DenseIndex = Vec<(BlockId, usize, usize)>;

/// The dense normal matrix `N = JᵀWᵀWJ` of all estimated blocks (tangent space, reduced and
/// eliminated), for small problems and datum computations. Returns `N` and where each block
/// sits in it.
pub fn dense_normal_matrix(problem: &Problem) -> Result<(DMatrix<f64>, DenseIndex), BaError> {
    let mut engine = Engine::new(problem, LinearSolverType::DenseSchur, usize::MAX)?;
    engine
        .linearize()
        .map_err(|(residual, source)| BaError::InitialEvaluation { residual, source })?;
    let layout = &engine.layout;
    let n = layout.num_tangent;
    let mut normal = DMatrix::zeros(n, n);
    for rl in &layout.residuals {
        let slots = &layout.slots[rl.slots.clone()];
        for sa in slots
            .iter()
            .filter(|s| s.jac_offset != crate::engine::layout::NONE)
        {
            let ba = &layout.blocks[sa.block];
            let ja = &engine.jacobian[sa.jac_offset..sa.jac_offset + rl.m * ba.tangent];
            for sb in slots
                .iter()
                .filter(|s| s.jac_offset != crate::engine::layout::NONE)
            {
                let bb = &layout.blocks[sb.block];
                let jb = &engine.jacobian[sb.jac_offset..sb.jac_offset + rl.m * bb.tangent];
                for r in 0..rl.m {
                    for i in 0..ba.tangent {
                        let a = ja[r * ba.tangent + i];
                        if a == 0.0 {
                            continue;
                        }
                        for j in 0..bb.tangent {
                            normal[(ba.tangent_offset + i, bb.tangent_offset + j)] +=
                                a * jb[r * bb.tangent + j];
                        }
                    }
                }
            }
        }
    }
    // Undo the Jacobi scaling: N = diag(1/s) Ñ diag(1/s).
    for j in 0..n {
        for i in 0..n {
            normal[(i, j)] /= engine.scale[i] * engine.scale[j];
        }
    }
    let index = layout
        .blocks
        .iter()
        .enumerate()
        .filter(|(_, b)| b.state != BlockState::Fixed)
        .map(|(i, b)| (BlockId(i), b.tangent_offset, b.tangent))
        .collect();
    Ok((normal, index))
}

impl Covariance {
    /// A cofactor matrix given densely over the blocks of `index`.
    pub fn from_dense(q: &DMatrix<f64>, index: &DenseIndex) -> Self {
        let n = q.nrows();
        Self {
            reduced: q.as_slice().to_vec(),
            n,
            reduced_index: index.iter().map(|&(id, o, t)| (id, (o, t))).collect(),
            eliminated: BTreeMap::new(),
            eliminated_cross: BTreeMap::new(),
        }
    }
}

/// The cofactor matrix of a rank-deficient normal matrix under the constraints `B x = 0`
/// (`B`: d × n with `B G` regular, `G`: n × d spanning the null space of `N`):
/// `Q_B = (N + BᵀB)⁻¹ − G (BG)⁻¹ (GᵀBᵀ)⁻¹ Gᵀ` (inner constraints when `B` is `Gᵀ` restricted
/// to the datum parameters).
pub fn constrained_cofactor(
    normal: &DMatrix<f64>,
    null_space: &DMatrix<f64>,
    constraints: &DMatrix<f64>,
) -> Result<DMatrix<f64>, BaError> {
    let bordered = normal + constraints.transpose() * constraints;
    let inv = bordered.try_inverse().ok_or_else(|| {
        BaError::RankDeficient("N + BᵀB is singular: the datum does not fix the defect".into())
    })?;
    let bg = constraints * null_space;
    let bg_inv = bg.try_inverse().ok_or_else(|| {
        BaError::RankDeficient("BG is singular: the constraints do not fix the datum".into())
    })?;
    Ok(inv - null_space * &bg_inv * bg_inv.transpose() * null_space.transpose())
}
