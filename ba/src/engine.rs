//! The numerical core behind [`crate::solve`]: flat layout, parallel evaluation, Schur
//! complement and the faer factorisations.
//!
//! One Levenberg–Marquardt iteration is four phases, each a method of [`Engine`] so the
//! benchmarks can time them separately:
//!
//! 1. [`Engine::linearize`] — residuals `r`, Jacobian `J` (tangent space, whitened, robustified),
//!    gradient `g = Jᵀr` and `diag(JᵀJ)` at the current point;
//! 2. [`Engine::reduce`] — for damping μ, eliminate the points: `S = U − W V⁻¹ Wᵀ`,
//!    `rhs = −g_c + W V⁻¹ g_e`;
//! 3. [`Engine::factorize`] — Cholesky of `S` (dense or sparse, symbolic analysis done once);
//! 4. [`Engine::back_substitute`] — `δc = S⁻¹ rhs`, `δe = V⁻¹(−g_e − Wᵀ δc)`.
//!
//! All buffers are allocated in [`Engine::new`]; the iteration itself allocates nothing.

pub(crate) mod evaluate;
pub(crate) mod layout;
pub(crate) mod linear;
pub(crate) mod schur;
pub(crate) mod scratch;
pub(crate) mod shared;
pub(crate) mod small;

use crate::error::BaError;
use crate::options::LinearSolverType;
use crate::problem::Problem;

use layout::Layout;
use linear::ReducedSolver;
use schur::Schur;
use scratch::ChunkScratch;

/// The solver state of one problem: layout, current and candidate point, linearisation, Schur
/// system and factorisation.
pub struct Engine<'p> {
    pub(crate) problem: &'p Problem,
    pub(crate) layout: Layout,
    /// Current point (ambient, all blocks).
    pub(crate) x: Vec<f64>,
    /// Trial point `x ⊞ δ`.
    pub(crate) x_candidate: Vec<f64>,
    /// Whitened, robustified residuals at `x`.
    pub(crate) residuals: Vec<f64>,
    /// Slot Jacobians at `x` (see [`layout`]).
    pub(crate) jacobian: Vec<f64>,
    /// Plus Jacobians of the non-Euclidean estimated blocks at `x`.
    pub(crate) plus_jacobian: Vec<f64>,
    /// `g̃ = J̃ᵀ r` (tangent, scaled).
    pub(crate) gradient: Vec<f64>,
    /// `diag(J̃ᵀJ̃)` (tangent, scaled).
    pub(crate) jtj_diagonal: Vec<f64>,
    /// Jacobi column scaling `s = 1/(1 + √diag(J₀ᵀJ₀))` from the first linearisation (as
    /// Ceres): the stored Jacobian, gradient, diagonal and step are those of the scaled
    /// variables `δ̃ = δ / s`, which keeps `S` well conditioned.
    pub(crate) scale: Vec<f64>,
    pub(crate) scale_ready: bool,
    /// The damping diagonal `μD` of `(J̃ᵀJ̃ + μD) δ̃ = −g̃`, set by the solver.
    pub(crate) damping: Vec<f64>,
    /// The step `δ̃` (tangent, scaled; `δ = s ∘ δ̃`).
    pub(crate) step: Vec<f64>,
    pub(crate) chunk_scratch: Vec<ChunkScratch>,
    pub(crate) schur: Schur,
    pub(crate) linear: ReducedSolver,
    /// Scratch of the largest ambient block size.
    pub(crate) block_scratch: Vec<f64>,
}

impl<'p> Engine<'p> {
    /// Builds the layout, the Schur structure and the symbolic factorisation of `problem`.
    pub fn new(
        problem: &'p Problem,
        linear_solver: LinearSolverType,
        dense_schur_max_size: usize,
    ) -> Result<Self, BaError> {
        let layout = Layout::new(problem)?;
        let mut x = Vec::with_capacity(layout.num_ambient);
        for b in &problem.blocks {
            x.extend_from_slice(&b.values);
        }
        let schur = Schur::new(&layout);
        let kind = match linear_solver {
            LinearSolverType::Auto if layout.num_reduced <= dense_schur_max_size => {
                LinearSolverType::DenseSchur
            }
            LinearSolverType::Auto => LinearSolverType::SparseSchur,
            other => other,
        };
        let linear = ReducedSolver::new(kind, &layout, &schur)?;
        let chunk_scratch = layout
            .chunks
            .iter()
            .map(|_| ChunkScratch::new(&layout))
            .collect();
        let max_ambient = layout.blocks.iter().map(|b| b.ambient).max().unwrap_or(0);
        Ok(Self {
            problem,
            x_candidate: x.clone(),
            x,
            residuals: vec![0.0; layout.num_residuals],
            jacobian: vec![0.0; layout.num_jacobian],
            plus_jacobian: vec![0.0; layout.num_plus_jacobian],
            gradient: vec![0.0; layout.num_tangent],
            jtj_diagonal: vec![0.0; layout.num_tangent],
            scale: vec![1.0; layout.num_tangent],
            scale_ready: false,
            damping: vec![0.0; layout.num_tangent],
            step: vec![0.0; layout.num_tangent],
            chunk_scratch,
            schur,
            linear,
            block_scratch: vec![0.0; 2 * max_ambient],
            layout,
        })
    }

    /// The linear solver in use (never `Auto`).
    pub fn linear_solver(&self) -> LinearSolverType {
        self.linear.kind()
    }

    pub fn num_reduced(&self) -> usize {
        self.layout.num_reduced
    }

    /// Sets the LM damping `μD` for trust-region radius `radius` (μ = 1/radius), with `D` the
    /// scaled `diag(J̃ᵀJ̃)` clamped to `[min_diagonal, max_diagonal]` (Ceres's
    /// `LevenbergMarquardtStrategy`).
    pub(crate) fn set_damping(&mut self, radius: f64, min_diagonal: f64, max_diagonal: f64) {
        for (out, &d) in self.damping.iter_mut().zip(&self.jtj_diagonal) {
            *out = d.clamp(min_diagonal, max_diagonal) / radius;
        }
    }

    /// Phase 2: the Schur complement `S` and `rhs` for the current damping. `false` when an
    /// eliminated block's `V` is not positive definite.
    pub fn reduce(&mut self) -> bool {
        self.schur
            .reduce(&self.layout, &self.jacobian, &self.gradient, &self.damping)
    }

    /// Phase 3: numeric Cholesky of `S`. `false` when `S` is not positive definite.
    pub fn factorize(&mut self) -> bool {
        self.linear.factorize(&self.schur.s_values).is_ok()
    }

    /// Phase 4: `δc` from the factorisation, then `δe` by back-substitution, into `step`.
    pub fn back_substitute(&mut self) {
        let nr = self.layout.num_reduced;
        self.step[..nr].copy_from_slice(&self.schur.rhs);
        self.linear.solve_in_place(&mut self.step[..nr]);
        self.schur
            .back_substitute(&self.layout, &self.gradient, &mut self.step);
    }

    /// Sets the damping for `radius` with Ceres's default diagonal bounds (benchmarks).
    pub fn set_trust_region_radius(&mut self, radius: f64) {
        self.set_damping(radius, 1e-6, 1e32);
    }

    /// The step of the last [`Engine::back_substitute`] (tangent, reduced blocks first).
    pub fn step(&self) -> &[f64] {
        &self.step
    }
}
