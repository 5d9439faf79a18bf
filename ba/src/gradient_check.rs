//! [`check_jacobians`]: a residual's analytic Jacobians against central differences (as Ceres's
//! `GradientChecker`). Every residual type has a test that calls it.

use crate::error::EvalError;
use crate::residual::Residual;

/// The largest disagreement found by [`check_jacobians`].
#[derive(Debug, Clone, PartialEq)]
pub struct JacobianCheck {
    /// `|analytic − numeric| / max(|analytic|, |numeric|, 1)` at the worst entry.
    pub max_relative_error: f64,
    /// Block, row and ambient column of the worst entry.
    pub worst: (usize, usize, usize),
    pub analytic: f64,
    pub numeric: f64,
}

/// Compares the Jacobians of `residual` at `parameters` with central differences of step
/// `h·max(1, |x|)` in each ambient coordinate.
pub fn check_jacobians(
    residual: &dyn Residual,
    parameters: &[&[f64]],
    h: f64,
) -> Result<JacobianCheck, EvalError> {
    let m = residual.num_residuals();
    let sizes = residual.parameter_block_sizes().to_vec();
    let mut analytic: Vec<Vec<f64>> = sizes.iter().map(|&n| vec![0.0; m * n]).collect();
    let mut r = vec![0.0; m];
    {
        let mut slots: Vec<Option<&mut [f64]>> = analytic
            .iter_mut()
            .map(|j| Some(j.as_mut_slice()))
            .collect();
        residual.evaluate(parameters, &mut r, Some(&mut slots))?;
    }
    let mut owned: Vec<Vec<f64>> = parameters.iter().map(|p| p.to_vec()).collect();
    let (mut plus, mut minus) = (vec![0.0; m], vec![0.0; m]);
    let mut worst = JacobianCheck {
        max_relative_error: 0.0,
        worst: (0, 0, 0),
        analytic: 0.0,
        numeric: 0.0,
    };
    for b in 0..sizes.len() {
        for c in 0..sizes[b] {
            let x0 = owned[b][c];
            let step = h * x0.abs().max(1.0);
            owned[b][c] = x0 + step;
            {
                let p: Vec<&[f64]> = owned.iter().map(|v| v.as_slice()).collect();
                residual.evaluate(&p, &mut plus, None)?;
            }
            owned[b][c] = x0 - step;
            {
                let p: Vec<&[f64]> = owned.iter().map(|v| v.as_slice()).collect();
                residual.evaluate(&p, &mut minus, None)?;
            }
            owned[b][c] = x0;
            for i in 0..m {
                let numeric = (plus[i] - minus[i]) / (2.0 * step);
                let a = analytic[b][i * sizes[b] + c];
                let err = (a - numeric).abs() / a.abs().max(numeric.abs()).max(1.0);
                if err > worst.max_relative_error || (b, i, c) == (0, 0, 0) {
                    worst = JacobianCheck {
                        max_relative_error: err,
                        worst: (b, i, c),
                        analytic: a,
                        numeric,
                    };
                }
            }
        }
    }
    Ok(worst)
}
