//! Variance-component estimation (Förstner's iterative estimator): the a priori σ of each
//! observation group scaled until every group's a-posteriori variance factor is 1.
//!
//! For group `g` after an adjustment, `σ̂²_g = v_gᵀ P_g v_g / r_g` with `r_g = Σ r_i` the sum of
//! the redundancy numbers of its components ([`orient_ba::reliability`]) — the group's share of
//! the redundancy. Its σ are multiplied by `σ̂_g` and the network is adjusted again, until every
//! `σ̂_g` is within [`VceOptions::tolerance`] of 1. The product of the factors is the group's
//! estimated σ over its given σ ([`VarianceComponent::sigma_factor`]), with the standard
//! deviation `≈ σ̂ / √(2 r_g)` of an estimated σ.
//!
//! Groups: the image points, the weighted control points, the distances, the GPS/INS poses.
//! Priors (IO, centre, system calibration) keep their σ: they are given, not measured here. A
//! group with a redundancy share below [`MIN_GROUP_REDUNDANCY`] is not estimated.

use orient_ba::models::network::{AdjustmentResult, Network, Observed, PointKind};

/// Groups whose share of the redundancy is below this are left at their σ. Low on purpose: GPS/INS
/// poses given far too small a σ hold a share of ~0.3 of the redundancy at first and recover as
/// their σ grow; the estimate's σ (`factor / √(2 r_g)`) says how little a small share
/// determines.
pub const MIN_GROUP_REDUNDANCY: f64 = 0.1;

/// Options of the estimation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VceOptions {
    /// Most adjustments.
    pub max_iterations: usize,
    /// Stop when every group's `|σ̂_g − 1|` is below this.
    pub tolerance: f64,
}

impl Default for VceOptions {
    fn default() -> Self {
        Self {
            max_iterations: 30,
            tolerance: 0.005,
        }
    }
}

/// An observation group of the estimation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VceGroup {
    ImagePoints,
    ControlPoints,
    Distances,
    GnssIns,
}

impl VceGroup {
    pub const ALL: [VceGroup; 4] = [
        VceGroup::ImagePoints,
        VceGroup::ControlPoints,
        VceGroup::Distances,
        VceGroup::GnssIns,
    ];

    /// The group's name, as the solver's observation groups call it.
    pub fn name(self) -> &'static str {
        match self {
            VceGroup::ImagePoints => "image points",
            VceGroup::ControlPoints => "control points",
            VceGroup::Distances => "distances",
            VceGroup::GnssIns => "GPS/INS",
        }
    }

    fn of(observed: Observed) -> Option<Self> {
        match observed {
            Observed::ImagePoint(_) => Some(VceGroup::ImagePoints),
            Observed::Control(_) => Some(VceGroup::ControlPoints),
            Observed::Distance(_) => Some(VceGroup::Distances),
            Observed::Ins(_) => Some(VceGroup::GnssIns),
            Observed::CentrePrior(_) | Observed::Prior => None,
        }
    }
}

/// The estimate of one group.
#[derive(Debug, Clone, PartialEq)]
pub struct VarianceComponent {
    pub group: VceGroup,
    /// Observation components in the group.
    pub components: usize,
    /// The group's share of the redundancy, `Σ r_i`, in the last adjustment.
    pub redundancy: f64,
    /// Estimated σ over the given σ (product over the iterations; 1: the given σ were right).
    pub sigma_factor: f64,
    /// Standard deviation of `sigma_factor` (`≈ sigma_factor / √(2 r_g)`).
    pub sigma_factor_sigma: f64,
    /// Whether the group was estimated (enough redundancy).
    pub estimated: bool,
}

/// What the estimation did.
#[derive(Debug, Clone, PartialEq)]
pub struct VceReport {
    pub options: VceOptions,
    /// Adjustments made.
    pub iterations: usize,
    /// Whether every factor reached the tolerance.
    pub converged: bool,
    pub components: Vec<VarianceComponent>,
}

impl VceReport {
    pub fn new(options: VceOptions) -> Self {
        Self {
            options,
            iterations: 0,
            converged: false,
            components: VceGroup::ALL
                .iter()
                .map(|&group| VarianceComponent {
                    group,
                    components: 0,
                    redundancy: 0.0,
                    sigma_factor: 1.0,
                    sigma_factor_sigma: 0.0,
                    estimated: false,
                })
                .collect(),
        }
    }

    /// After an adjustment of `net` with `result`: the groups' variance factors, their σ scaled
    /// in `net`; returns whether to adjust again.
    pub fn step(&mut self, net: &mut Network, result: &AdjustmentResult) -> bool {
        self.iterations += 1;
        let mut worst = 0.0f64;
        for c in &mut self.components {
            let (mut components, mut redundancy) = (0, 0.0);
            for r in &result.reliability {
                if VceGroup::of(r.observed) == Some(c.group) {
                    components += 1;
                    redundancy += r.figures.redundancy;
                }
            }
            c.components = components;
            c.redundancy = redundancy;
            let cost = result
                .summary
                .groups
                .iter()
                .find(|g| g.name == c.group.name())
                .map_or(0.0, |g| g.cost);
            c.estimated = redundancy >= MIN_GROUP_REDUNDANCY && cost.is_finite();
            if !c.estimated {
                continue;
            }
            let factor = (2.0 * cost / redundancy).sqrt();
            c.sigma_factor *= factor;
            c.sigma_factor_sigma = c.sigma_factor / (2.0 * redundancy).sqrt();
            worst = worst.max((factor - 1.0).abs());
            scale_sigma(net, c.group, factor);
        }
        self.converged = worst < self.options.tolerance;
        !self.converged && self.iterations < self.options.max_iterations
    }
}

/// Multiplies the σ of `group`'s observations in `net` by `factor`.
fn scale_sigma(net: &mut Network, group: VceGroup, factor: f64) {
    match group {
        VceGroup::ImagePoints => {
            for o in &mut net.observations {
                o.sigma_mm *= factor;
            }
        }
        VceGroup::ControlPoints => {
            for p in &mut net.points {
                if let PointKind::ControlWeighted { sigma } = &mut p.kind {
                    *sigma = sigma.map(|s| s * factor);
                }
            }
        }
        VceGroup::Distances => {
            for d in &mut net.distances {
                d.sigma *= factor;
            }
        }
        VceGroup::GnssIns => {
            for o in &mut net.ins_observations {
                o.covariance *= factor * factor;
            }
        }
    }
}
