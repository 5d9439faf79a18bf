//! Observations of parameters: a prior on any block, and a distance between two points
//! (a scale bar).

use crate::error::EvalError;
use crate::residual::{JacobianSlots, Residual};

/// A prior on a whole parameter block: `r = x − x₀` (ambient). Weight it with
/// `ResidualBlock::with_sqrt_information(diag(1/σᵢ))`; a zero weight leaves a component free.
#[derive(Debug, Clone, PartialEq)]
pub struct Prior {
    pub mean: Vec<f64>,
    sizes: [usize; 1],
}

impl Prior {
    pub fn new(mean: &[f64]) -> Self {
        Self {
            mean: mean.to_vec(),
            sizes: [mean.len()],
        }
    }
}

impl Residual for Prior {
    fn num_residuals(&self) -> usize {
        self.mean.len()
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &self.sizes
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let n = self.mean.len();
        for i in 0..n {
            residuals[i] = parameters[0][i] - self.mean[i];
        }
        if let Some(jac) = jacobians {
            if let Some(j) = jac[0].as_deref_mut() {
                j.fill(0.0);
                for i in 0..n {
                    j[i * n + i] = 1.0;
                }
            }
        }
        Ok(())
    }
}

/// A measured distance between two points (map units): `r = |X_b − X_a| − d`.
/// Blocks: point a (3), point b (3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distance {
    pub distance: f64,
}

const DISTANCE_BLOCKS: [usize; 2] = [3, 3];

impl Residual for Distance {
    fn num_residuals(&self) -> usize {
        1
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &DISTANCE_BLOCKS
    }

    fn evaluate(
        &self,
        parameters: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let (a, b) = (parameters[0], parameters[1]);
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if len == 0.0 {
            return Err(EvalError::new("the two points of a distance coincide"));
        }
        residuals[0] = len - self.distance;
        if let Some(jac) = jacobians {
            let u = [d[0] / len, d[1] / len, d[2] / len];
            if let Some(j) = jac[0].as_deref_mut() {
                j.copy_from_slice(&[-u[0], -u[1], -u[2]]);
            }
            if let Some(j) = jac[1].as_deref_mut() {
                j.copy_from_slice(&u);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check_jacobians;

    #[test]
    fn jacobians_match_central_differences() {
        let d = Distance { distance: 1.0 };
        let c = check_jacobians(&d, &[&[0.1, 0.2, 0.3], &[1.0, -0.5, 2.0]], 1e-6).unwrap();
        assert!(c.max_relative_error < 1e-8, "{c:?}");
        let p = Prior::new(&[1.0, 2.0]);
        let c = check_jacobians(&p, &[&[0.5, 0.7]], 1e-6).unwrap();
        assert!(c.max_relative_error < 1e-8, "{c:?}");
        let mut r = [0.0];
        assert!(d.evaluate(&[&[1.0; 3], &[1.0; 3]], &mut r, None).is_err());
    }
}
