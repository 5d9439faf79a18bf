//! The fixed-interval Rauch–Tung–Striebel smoother over a closed-loop forward pass, and the
//! navigation solution (forward or smoothed) at every epoch of the pass.
//!
//! With feedback, the forward error state is zero after every epoch; the correction `c_k` fed
//! back at kept epoch `k` moved the nominal from `N⁻_k` to `N⁺_k`. Backwards over the kept epochs:
//!
//! ```text
//! G_k     = P⁺_k Φ_{k+1}ᵀ (P⁻_{k+1})⁻¹
//! δx^s_k  = G_k (δx^s_{k+1} + c_{k+1})        (errors relative to N⁺_k; δx^s_K = 0)
//! P^s_k   = P⁺_k + G_k (P^s_{k+1} − P⁻_{k+1}) G_kᵀ
//! ```
//!
//! Between kept epochs `k` and `k+1` (at most a second apart) the navigation error is
//! interpolated linearly in time from `δx^s_k` (relative to `N⁺_k`) to `δx^s_{k+1} + c_{k+1}`
//! (relative to `N⁻_{k+1}`, where the uncorrected nominal arrives) and applied to each nominal
//! state; σ likewise. Memory: two 9-vectors per kept epoch beyond the forward pass.

use nalgebra::{DMatrix, DVector};

use crate::error::{InsError, IntegrationError};
use crate::geodesy::Ellipsoid;
use crate::integration::{correct_navigation, ForwardPass, KeptEpoch};
use crate::kalman::rts_step;
use crate::mechanization::NavState;
use crate::progress::{ignore_progress, Progress, ProgressFn};
use crate::time::GpsTime;

/// Navigation error (9: δr NED m, δv NED m/s, φ NED rad) and its σ at one side of a kept epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavCorrection {
    pub error: [f64; 9],
    pub sigma: [f64; 9],
}

/// The corrections at a kept epoch: `after` relative to the corrected nominal state of the
/// epoch, `before` relative to the nominal as it arrived there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochCorrection {
    pub state_index: usize,
    pub time: GpsTime,
    pub before: NavCorrection,
    pub after: NavCorrection,
}

/// One epoch of a navigation solution with the σ of position (NED, m), velocity (NED, m/s) and
/// attitude (about N, E, D, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolutionEpoch {
    pub state: NavState,
    pub sigma: [f64; 9],
}

impl SolutionEpoch {
    /// σ of roll, pitch, heading (rad) from the attitude-error σ about N, E, D: the level
    /// errors rotated into the heading frame (`σ_roll² = cos²ψ σ_N² + sin²ψ σ_E²`, `σ_pitch² =
    /// sin²ψ σ_N² + cos²ψ σ_E²`), `σ_heading = σ_D` (correlations neglected; exact for level
    /// flight).
    pub fn sigma_roll_pitch_heading(&self) -> [f64; 3] {
        let r = self.state.rot_nav_from_body.to_rotation_matrix();
        let heading = r[(1, 0)].atan2(r[(0, 0)]);
        let (s, c) = heading.sin_cos();
        let (n2, e2) = (self.sigma[6].powi(2), self.sigma[7].powi(2));
        [
            (c * c * n2 + s * s * e2).sqrt(),
            (s * s * n2 + c * c * e2).sqrt(),
            self.sigma[8],
        ]
    }
}

/// A navigation solution over a forward pass: corrections at the kept epochs.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub corrections: Vec<EpochCorrection>,
    /// Smoothed full error state σ at each kept epoch (`None` for the forward solution).
    pub smoothed_sigma: Option<Vec<DVector<f64>>>,
}

fn nav_part(x: Option<&DVector<f64>>, p: &DMatrix<f64>) -> NavCorrection {
    let mut c = NavCorrection {
        error: [0.0; 9],
        sigma: [0.0; 9],
    };
    for k in 0..9 {
        c.error[k] = x.map_or(0.0, |x| x[k]);
        c.sigma[k] = p[(k, k)].max(0.0).sqrt();
    }
    c
}

/// The forward solution: no corrections, σ from `P⁺` after and `P⁻` before each kept epoch.
pub fn forward_solution(pass: &ForwardPass) -> Solution {
    let corrections = pass
        .kept
        .iter()
        .map(|k| EpochCorrection {
            state_index: k.state_index,
            time: k.time,
            before: nav_part(None, &k.predicted),
            after: nav_part(None, &k.updated),
        })
        .collect();
    Solution {
        corrections,
        smoothed_sigma: None,
    }
}

/// The RTS-smoothed solution (see the module doc).
pub fn smooth(pass: &ForwardPass) -> Result<Solution, InsError> {
    smooth_with_progress(pass, &mut ignore_progress)
}

/// The number of kept epochs between two progress reports of the smoother.
const PROGRESS_EPOCHS: usize = 256;

/// [`smooth`], reporting the task `"smoother"` to `progress`: the kept epochs smoothed so
/// far (backwards from the last), every [`PROGRESS_EPOCHS`] epochs and at the end.
pub fn smooth_with_progress(
    pass: &ForwardPass,
    progress: &mut ProgressFn<'_>,
) -> Result<Solution, InsError> {
    let kept = &pass.kept;
    let mut report = |done: usize| {
        progress(Progress {
            task: "smoother",
            done: done as f64,
            total: kept.len().max(1) as f64,
            unit: "epochs",
        })
    };
    let Some(last) = kept.last() else {
        report(1);
        return Ok(Solution {
            corrections: Vec::new(),
            smoothed_sigma: Some(Vec::new()),
        });
    };
    let n = pass.layout.dim;
    if kept
        .iter()
        .any(|k| k.updated.nrows() != n || k.predicted.nrows() != n || k.transition.nrows() != n)
    {
        return Err(IntegrationError::NotKeptForSmoother.into());
    }
    let mut corrections = Vec::with_capacity(kept.len());
    let mut sigmas = Vec::with_capacity(kept.len());
    let mut x_s = DVector::zeros(n);
    let mut p_s = last.updated.clone();
    let before = |x: &DVector<f64>, c: &Option<DVector<f64>>| match c {
        Some(c) => x + c,
        None => x.clone(),
    };
    let record = |epoch: &KeptEpoch, x: &DVector<f64>, p: &DMatrix<f64>| {
        (
            EpochCorrection {
                state_index: epoch.state_index,
                time: epoch.time,
                before: nav_part(Some(&before(x, &epoch.correction)), p),
                after: nav_part(Some(x), p),
            },
            p.diagonal().map(|v| v.max(0.0).sqrt()),
        )
    };
    let (c, s) = record(last, &x_s, &p_s);
    corrections.push(c);
    sigmas.push(s);
    for k in (0..kept.len() - 1).rev() {
        let smoothed = kept.len() - 1 - k;
        if smoothed % PROGRESS_EPOCHS == 0 {
            report(smoothed);
        }
        let (cur, next) = (&kept[k], &kept[k + 1]);
        // The forward error after feedback is zero: d = δx^s_{k+1} + c_{k+1}, δx^s_k = G d.
        (x_s, p_s) = rts_step(
            &cur.updated,
            &next.predicted,
            &next.transition,
            &before(&x_s, &next.correction),
            &p_s,
        )?;
        let (c, s) = record(cur, &x_s, &p_s);
        corrections.push(c);
        sigmas.push(s);
    }
    corrections.reverse();
    sigmas.reverse();
    report(kept.len());
    Ok(Solution {
        corrections,
        smoothed_sigma: Some(sigmas),
    })
}

impl Solution {
    /// The solution at every state of the pass, in time order.
    pub fn epochs<'a>(&'a self, pass: &'a ForwardPass) -> impl Iterator<Item = SolutionEpoch> + 'a {
        let e: Ellipsoid = pass.ellipsoid;
        let mut segment = 0usize;
        (0..pass.states.len()).filter_map(move |i| {
            let c = &self.corrections;
            if c.is_empty() {
                return None;
            }
            while segment + 1 < c.len() && c[segment + 1].state_index < i {
                segment += 1;
            }
            let state = &pass.states[i];
            let (error, sigma) = if i <= c[0].state_index {
                (c[0].after.error, c[0].after.sigma)
            } else if segment + 1 >= c.len() {
                let l = &c[c.len() - 1];
                (l.after.error, l.after.sigma)
            } else if c[segment + 1].state_index == i {
                (c[segment + 1].after.error, c[segment + 1].after.sigma)
            } else {
                let (a, b) = (&c[segment], &c[segment + 1]);
                let u = ((state.time - a.time) / (b.time - a.time)).clamp(0.0, 1.0);
                let mut error = [0.0; 9];
                let mut sigma = [0.0; 9];
                for k in 0..9 {
                    error[k] = a.after.error[k] + u * (b.before.error[k] - a.after.error[k]);
                    sigma[k] = a.after.sigma[k] + u * (b.before.sigma[k] - a.after.sigma[k]);
                }
                (error, sigma)
            };
            Some(SolutionEpoch {
                state: correct_navigation(&e, state, &error),
                sigma,
            })
        })
    }
}
