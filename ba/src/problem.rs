//! [`Problem`]: what the user builds — parameter blocks, residual blocks, observation groups.
//!
//! The solver turns a problem into its internal [`crate::engine::Engine`] layout (flat parameter
//! vector, Jacobian storage, Schur structure) when it starts, and writes the estimates back
//! into the problem's blocks when it ends.

use std::sync::Arc;

use crate::error::BaError;
use crate::loss::RobustLoss;
use crate::manifold::{Euclidean, Manifold};
use crate::residual::{Residual, MAX_BLOCKS_PER_RESIDUAL};

/// Handle of a parameter block (its index in order of creation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BlockId(pub(crate) usize);

impl BlockId {
    pub fn index(self) -> usize {
        self.0
    }
}

/// Handle of a residual block (its index in order of creation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ResidualId(pub(crate) usize);

impl ResidualId {
    pub fn index(self) -> usize {
        self.0
    }
}

/// Handle of an observation group (image points, control points, …): the solver reports the
/// cost per group, and σ0 per group is computed from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GroupId(pub(crate) usize);

impl GroupId {
    /// The group every residual belongs to unless told otherwise.
    pub const DEFAULT: GroupId = GroupId(0);

    pub fn index(self) -> usize {
        self.0
    }
}

/// How the solver treats a parameter block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BlockState {
    /// Estimated, in the reduced (camera) system.
    #[default]
    Free,
    /// Held at its value; residuals still see it, no Jacobian is asked for.
    Fixed,
    /// Estimated, but eliminated by the Schur complement before the reduced system is solved
    /// and recovered by back-substitution (object points). A residual may touch at most one
    /// eliminated block.
    Eliminated,
}

pub(crate) struct ParameterBlock {
    pub(crate) values: Vec<f64>,
    pub(crate) manifold: Arc<dyn Manifold>,
    pub(crate) state: BlockState,
    /// The block's name and its ambient components' names, for reports.
    pub(crate) name: Option<(String, Vec<String>)>,
}

/// A residual with the blocks it reads, its weight, robust loss and group.
pub struct ResidualBlock {
    pub(crate) residual: Box<dyn Residual>,
    pub(crate) blocks: Vec<BlockId>,
    pub(crate) loss: RobustLoss,
    /// Row-major m × m square-root information `W` (`WᵀW = Σ⁻¹`), or `None` for `W = I`.
    pub(crate) sqrt_information: Option<Vec<f64>>,
    pub(crate) group: GroupId,
}

impl ResidualBlock {
    /// A residual of the given blocks with unit weight, no robust loss, in the default group.
    pub fn new(residual: impl Residual + 'static, blocks: &[BlockId]) -> Self {
        Self::from_box(Box::new(residual), blocks)
    }

    pub fn from_box(residual: Box<dyn Residual>, blocks: &[BlockId]) -> Self {
        Self {
            residual,
            blocks: blocks.to_vec(),
            loss: RobustLoss::Trivial,
            sqrt_information: None,
            group: GroupId::DEFAULT,
        }
    }

    /// Applies the robust loss ρ to the whitened residual.
    pub fn with_loss(mut self, loss: RobustLoss) -> Self {
        self.loss = loss;
        self
    }

    /// Weights the residual by a row-major m × m square-root information matrix `W`
    /// (`WᵀW = Σ⁻¹`; e.g. `diag(1/σ)`): the solver minimises `½ρ(|W r|²)`.
    pub fn with_sqrt_information(mut self, sqrt_information: Vec<f64>) -> Self {
        self.sqrt_information = Some(sqrt_information);
        self
    }

    /// Weights every component by `1/σ`.
    pub fn with_sigma(self, sigma: f64) -> Self {
        let m = self.residual.num_residuals();
        let mut w = vec![0.0; m * m];
        for i in 0..m {
            w[i * m + i] = 1.0 / sigma;
        }
        self.with_sqrt_information(w)
    }

    pub fn in_group(mut self, group: GroupId) -> Self {
        self.group = group;
        self
    }
}

/// A non-linear least-squares problem `min ½ Σᵢ ρᵢ(|Wᵢ rᵢ(x)|²)`.
pub struct Problem {
    pub(crate) blocks: Vec<ParameterBlock>,
    pub(crate) residuals: Vec<ResidualBlock>,
    pub(crate) groups: Vec<String>,
}

impl Default for Problem {
    fn default() -> Self {
        Self::new()
    }
}

impl Problem {
    pub fn new() -> Self {
        Self {
            blocks: Vec::new(),
            residuals: Vec::new(),
            groups: vec!["default".to_string()],
        }
    }

    /// Adds a Euclidean parameter block initialised to `values`.
    pub fn add_parameter_block(&mut self, values: &[f64]) -> BlockId {
        self.blocks.push(ParameterBlock {
            values: values.to_vec(),
            manifold: Arc::new(Euclidean(values.len())),
            state: BlockState::Free,
            name: None,
        });
        BlockId(self.blocks.len() - 1)
    }

    /// Adds a parameter block on a manifold; `values.len()` must be its ambient size.
    pub fn add_parameter_block_on(
        &mut self,
        values: &[f64],
        manifold: Arc<dyn Manifold>,
    ) -> Result<BlockId, BaError> {
        if values.len() != manifold.ambient_size() {
            return Err(BaError::ParameterBlock {
                block: self.blocks.len(),
                message: format!(
                    "{} values given, manifold {manifold:?} has ambient size {}",
                    values.len(),
                    manifold.ambient_size()
                ),
            });
        }
        self.blocks.push(ParameterBlock {
            values: values.to_vec(),
            manifold,
            state: BlockState::Free,
            name: None,
        });
        Ok(BlockId(self.blocks.len() - 1))
    }

    pub fn set_block_state(&mut self, block: BlockId, state: BlockState) {
        self.blocks[block.0].state = state;
    }

    /// Names a block and its ambient components (e.g. `camera 1` and `c, xp, yp, …`) for
    /// determinability messages and reports.
    pub fn set_block_name(&mut self, block: BlockId, name: impl Into<String>, components: &[&str]) {
        self.blocks[block.0].name = Some((
            name.into(),
            components.iter().map(|c| c.to_string()).collect(),
        ));
    }

    /// A readable name of tangent direction `k` of a block: `camera 1 K3`, `image 4 rotation δ2`
    /// or `block 17[2]`.
    pub fn tangent_name(&self, block: BlockId, k: usize) -> String {
        let b = &self.blocks[block.0];
        let ambient = b.manifold.tangent_to_ambient(k);
        match (&b.name, ambient) {
            (Some((name, comps)), Some(a)) if a < comps.len() => format!("{name} {}", comps[a]),
            (Some((name, _)), _) => format!("{name} δ{k}"),
            (None, Some(a)) => format!("block {}[{a}]", block.0),
            (None, None) => format!("block {} δ{k}", block.0),
        }
    }

    pub fn block_state(&self, block: BlockId) -> BlockState {
        self.blocks[block.0].state
    }

    /// The current values of a block (the estimate after [`crate::solve`]).
    pub fn parameters(&self, block: BlockId) -> &[f64] {
        &self.blocks[block.0].values
    }

    pub fn set_parameters(&mut self, block: BlockId, values: &[f64]) {
        self.blocks[block.0].values.copy_from_slice(values);
    }

    /// Adds an observation group with a name for reports.
    pub fn add_group(&mut self, name: impl Into<String>) -> GroupId {
        self.groups.push(name.into());
        GroupId(self.groups.len() - 1)
    }

    pub fn group_name(&self, group: GroupId) -> &str {
        &self.groups[group.0]
    }

    pub fn num_groups(&self) -> usize {
        self.groups.len()
    }

    /// Adds an unweighted residual of the given blocks.
    pub fn add_residual(
        &mut self,
        residual: impl Residual + 'static,
        blocks: &[BlockId],
    ) -> Result<ResidualId, BaError> {
        self.add_residual_block(ResidualBlock::new(residual, blocks))
    }

    /// Adds a residual block after checking its shape against its blocks.
    pub fn add_residual_block(&mut self, block: ResidualBlock) -> Result<ResidualId, BaError> {
        let index = self.residuals.len();
        let fail = |message: String| BaError::ResidualBlock {
            residual: index,
            message,
        };
        let sizes = block.residual.parameter_block_sizes();
        let m = block.residual.num_residuals();
        if m == 0 {
            return Err(fail("zero residuals".into()));
        }
        if sizes.len() != block.blocks.len() {
            return Err(fail(format!(
                "the residual declares {} parameter blocks, {} were given",
                sizes.len(),
                block.blocks.len()
            )));
        }
        if sizes.len() > MAX_BLOCKS_PER_RESIDUAL {
            return Err(fail(format!(
                "{} parameter blocks, at most {MAX_BLOCKS_PER_RESIDUAL} are supported",
                sizes.len()
            )));
        }
        for (k, (&id, &size)) in block.blocks.iter().zip(sizes).enumerate() {
            let Some(p) = self.blocks.get(id.0) else {
                return Err(fail(format!("parameter block {} does not exist", id.0)));
            };
            if p.values.len() != size {
                return Err(fail(format!(
                    "block {k} (parameter block {}) has {} values, the residual expects {size}",
                    id.0,
                    p.values.len()
                )));
            }
            if block.blocks[..k].contains(&id) {
                return Err(fail(format!("parameter block {} is passed twice", id.0)));
            }
        }
        if let Some(w) = &block.sqrt_information {
            if w.len() != m * m {
                return Err(fail(format!(
                    "square-root information has {} entries, expected {m}×{m}",
                    w.len()
                )));
            }
            if w.iter().any(|v| !v.is_finite()) {
                return Err(fail("square-root information is not finite".into()));
            }
        }
        if !block.loss.is_valid() {
            return Err(fail(format!("invalid robust loss {:?}", block.loss)));
        }
        if block.group.0 >= self.groups.len() {
            return Err(fail(format!("group {} does not exist", block.group.0)));
        }
        self.residuals.push(block);
        Ok(ResidualId(index))
    }

    pub fn num_parameter_blocks(&self) -> usize {
        self.blocks.len()
    }

    pub fn num_residual_blocks(&self) -> usize {
        self.residuals.len()
    }

    /// Σ m over residual blocks.
    pub fn num_residuals(&self) -> usize {
        self.residuals
            .iter()
            .map(|r| r.residual.num_residuals())
            .sum()
    }

    /// Σ ambient sizes over all blocks.
    pub fn num_parameters(&self) -> usize {
        self.blocks.iter().map(|b| b.values.len()).sum()
    }
}
