//! The engine on small problems with known answers: weights and groups, fixed blocks, robust
//! losses, SO(3) manifolds, evaluation errors, dense vs sparse Schur.

use std::sync::Arc;

use nalgebra::{UnitQuaternion, Vector3};
use orient_ba::{
    check_jacobians, solve, BaError, BlockState, EvalError, JacobianSlots, LinearSolverType,
    Options, Problem, Residual, ResidualBlock, RobustLoss, So3Quaternion, So3RotationVector,
};
use orient_ins::{exp_so3, left_jacobian_so3, skew};

/// `r = x − y` for a block of size n.
struct Difference {
    y: Vec<f64>,
    sizes: [usize; 1],
}

impl Difference {
    fn new(y: &[f64]) -> Self {
        Self {
            y: y.to_vec(),
            sizes: [y.len()],
        }
    }
}

impl Residual for Difference {
    fn num_residuals(&self) -> usize {
        self.y.len()
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &self.sizes
    }
    fn evaluate(
        &self,
        p: &[&[f64]],
        r: &mut [f64],
        j: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let n = self.y.len();
        for i in 0..n {
            r[i] = p[0][i] - self.y[i];
        }
        if let Some(j) = j {
            if let Some(j0) = j[0].as_deref_mut() {
                j0.fill(0.0);
                for i in 0..n {
                    j0[i * n + i] = 1.0;
                }
            }
        }
        Ok(())
    }
}

#[test]
fn weighted_mean_with_groups_and_a_fixed_block() {
    let mut problem = Problem::new();
    let x = problem.add_parameter_block(&[10.0]);
    let fixed = problem.add_parameter_block(&[3.0]);
    problem.set_block_state(fixed, BlockState::Fixed);
    let precise = problem.add_group("precise");
    let coarse = problem.add_group("coarse");
    let obs = [(1.0, 0.1, precise), (1.2, 0.1, precise), (2.0, 1.0, coarse)];
    for &(y, sigma, g) in &obs {
        problem
            .add_residual_block(
                ResidualBlock::new(Difference::new(&[y]), &[x])
                    .with_sigma(sigma)
                    .in_group(g),
            )
            .unwrap();
    }
    problem
        .add_residual_block(ResidualBlock::new(Difference::new(&[0.0]), &[fixed]))
        .unwrap();
    let tight = Options {
        function_tolerance: 1e-15,
        parameter_tolerance: 1e-15,
        ..Options::default()
    };
    let summary = solve(&mut problem, &tight).unwrap();
    let w: Vec<f64> = obs.iter().map(|o| 1.0 / (o.1 * o.1)).collect();
    let mean = obs.iter().zip(&w).map(|(o, w)| o.0 * w).sum::<f64>() / w.iter().sum::<f64>();
    assert!(
        (problem.parameters(x)[0] - mean).abs() < 1e-10,
        "{}",
        problem.parameters(x)[0]
    );
    assert_eq!(problem.parameters(fixed), &[3.0]);
    // Group costs: ½ Σ ((x − y)/σ)² per group; the fixed block's residual is in "default".
    let group = |name: &str| summary.groups.iter().find(|g| g.name == name).unwrap();
    let cost = |g| {
        obs.iter()
            .filter(|o| o.2 == g)
            .map(|o| 0.5 * ((mean - o.0) / o.1).powi(2))
            .sum::<f64>()
    };
    assert!((group("precise").cost - cost(precise)).abs() < 1e-9);
    assert!((group("coarse").cost - cost(coarse)).abs() < 1e-9);
    assert!((group("default").cost - 4.5).abs() < 1e-12);
    assert_eq!(group("precise").num_residual_blocks, 2);
    assert!(
        summary.termination.is_converged(),
        "{}",
        summary.termination
    );
}

/// `r = a·t + b − y` for a line fit; blocks [a, b].
struct LinePoint {
    t: f64,
    y: f64,
}

impl Residual for LinePoint {
    fn num_residuals(&self) -> usize {
        1
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[2]
    }
    fn evaluate(
        &self,
        p: &[&[f64]],
        r: &mut [f64],
        j: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        r[0] = p[0][0] * self.t + p[0][1] - self.y;
        if let Some(j) = j {
            if let Some(j0) = j[0].as_deref_mut() {
                j0.copy_from_slice(&[self.t, 1.0]);
            }
        }
        Ok(())
    }
}

fn fit_line(loss: RobustLoss) -> [f64; 2] {
    let mut problem = Problem::new();
    let ab = problem.add_parameter_block(&[0.0, 0.0]);
    for i in 0..50 {
        let t = i as f64 * 0.2;
        // Deterministic ±0.01 noise, and every 7th point a gross outlier.
        let noise = if i % 2 == 0 { 0.01 } else { -0.01 };
        let y = 2.0 * t - 1.0 + noise + if i % 7 == 3 { 25.0 } else { 0.0 };
        problem
            .add_residual_block(ResidualBlock::new(LinePoint { t, y }, &[ab]).with_loss(loss))
            .unwrap();
    }
    let summary = solve(
        &mut problem,
        &Options {
            max_num_iterations: 200,
            ..Options::default()
        },
    )
    .unwrap();
    assert!(
        summary.termination.is_converged(),
        "{}",
        summary.termination
    );
    [problem.parameters(ab)[0], problem.parameters(ab)[1]]
}

#[test]
fn robust_losses_reject_gross_outliers() {
    let plain = fit_line(RobustLoss::Trivial);
    assert!(
        (plain[1] + 1.0).abs() > 1.0,
        "least squares is pulled away: {plain:?}"
    );
    for loss in [RobustLoss::Cauchy(0.1), RobustLoss::Huber(0.05)] {
        let ab = fit_line(loss);
        assert!(
            (ab[0] - 2.0).abs() < 0.01 && (ab[1] + 1.0).abs() < 0.05,
            "{loss:?}: {ab:?}"
        );
    }
}

/// `r = Exp(φ) p + t − q`; blocks [φ (rotation vector), t].
struct Alignment {
    p: Vector3<f64>,
    q: Vector3<f64>,
}

impl Residual for Alignment {
    fn num_residuals(&self) -> usize {
        3
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[3, 3]
    }
    fn evaluate(
        &self,
        x: &[&[f64]],
        r: &mut [f64],
        j: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        let phi = Vector3::new(x[0][0], x[0][1], x[0][2]);
        let rp = exp_so3(&phi) * self.p;
        let res = rp + Vector3::new(x[1][0], x[1][1], x[1][2]) - self.q;
        r.copy_from_slice(res.as_slice());
        if let Some(j) = j {
            if let Some(jr) = j[0].as_deref_mut() {
                let d = -skew(&rp) * left_jacobian_so3(&phi);
                for a in 0..3 {
                    for b in 0..3 {
                        jr[a * 3 + b] = d[(a, b)];
                    }
                }
            }
            if let Some(jt) = j[1].as_deref_mut() {
                jt.fill(0.0);
                jt[0] = 1.0;
                jt[4] = 1.0;
                jt[8] = 1.0;
            }
        }
        Ok(())
    }
}

#[test]
fn rotation_vector_manifold_recovers_a_large_rotation() {
    let truth = Vector3::new(0.9, -1.4, 2.1);
    let t = Vector3::new(1.0, 2.0, -3.0);
    let mut problem = Problem::new();
    let rot = problem
        .add_parameter_block_on(&[0.0, 0.0, 0.0], Arc::new(So3RotationVector))
        .unwrap();
    let tr = problem.add_parameter_block(&[0.0; 3]);
    for i in 0..20 {
        let f = i as f64;
        let p = Vector3::new((0.7 * f).sin(), (1.3 * f).cos(), 0.1 * f - 1.0);
        let q = exp_so3(&truth) * p + t;
        let res = Alignment { p, q };
        let c = check_jacobians(&res, &[&[0.3, 0.2, -0.1], &[0.0; 3]], 1e-6).unwrap();
        assert!(c.max_relative_error < 1e-7, "{c:?}");
        problem.add_residual(res, &[rot, tr]).unwrap();
    }
    let summary = solve(&mut problem, &Options::default()).unwrap();
    let est = problem.parameters(rot);
    let err = orient_ins::log_so3(
        &(exp_so3(&truth).transpose() * exp_so3(&Vector3::new(est[0], est[1], est[2]))),
    );
    assert!(
        err.norm() < 1e-9,
        "rotation error {err:?} ({})",
        summary.brief_report()
    );
}

/// `r = q − q₀` on a unit quaternion block (4 residuals).
struct QuaternionPrior {
    q0: [f64; 4],
}

impl Residual for QuaternionPrior {
    fn num_residuals(&self) -> usize {
        4
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[4]
    }
    fn evaluate(
        &self,
        x: &[&[f64]],
        r: &mut [f64],
        j: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        for i in 0..4 {
            r[i] = x[0][i] - self.q0[i];
        }
        if let Some(j) = j {
            if let Some(j0) = j[0].as_deref_mut() {
                j0.fill(0.0);
                for i in 0..4 {
                    j0[i * 4 + i] = 1.0;
                }
            }
        }
        Ok(())
    }
}

#[test]
fn quaternion_manifold_stays_unit_and_converges() {
    let target = UnitQuaternion::from_scaled_axis(Vector3::new(0.4, 0.2, -0.9));
    let q0 = [target.w, target.i, target.j, target.k];
    let mut problem = Problem::new();
    let q = problem
        .add_parameter_block_on(&[1.0, 0.0, 0.0, 0.0], Arc::new(So3Quaternion))
        .unwrap();
    problem.add_residual(QuaternionPrior { q0 }, &[q]).unwrap();
    solve(&mut problem, &Options::default()).unwrap();
    let est = problem.parameters(q);
    let norm = est.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-14, "|q| = {norm}");
    for i in 0..4 {
        assert!((est[i] - q0[i]).abs() < 1e-9, "{est:?} vs {q0:?}");
    }
}

/// Fails to evaluate when its parameter is negative.
struct SquareRoot;

impl Residual for SquareRoot {
    fn num_residuals(&self) -> usize {
        1
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[1]
    }
    fn evaluate(
        &self,
        x: &[&[f64]],
        r: &mut [f64],
        j: Option<JacobianSlots<'_, '_>>,
    ) -> Result<(), EvalError> {
        if x[0][0] < 0.0 {
            return Err(EvalError::new("square root of a negative number"));
        }
        r[0] = x[0][0].sqrt() - 2.0;
        if let Some(j) = j {
            if let Some(j0) = j[0].as_deref_mut() {
                j0[0] = 0.5 / x[0][0].sqrt();
            }
        }
        Ok(())
    }
}

#[test]
fn evaluation_errors_name_the_residual() {
    let mut problem = Problem::new();
    let good = problem.add_parameter_block(&[1.0]);
    let bad = problem.add_parameter_block(&[-1.0]);
    problem.add_residual(SquareRoot, &[good]).unwrap();
    problem.add_residual(SquareRoot, &[bad]).unwrap();
    match solve(&mut problem, &Options::default()) {
        Err(BaError::InitialEvaluation { residual, .. }) => assert_eq!(residual, 1),
        other => panic!("{other:?}"),
    }
    // From a valid start, steps into the invalid region are rejected, not fatal.
    let mut problem = Problem::new();
    let x = problem.add_parameter_block(&[0.01]);
    problem.add_residual(SquareRoot, &[x]).unwrap();
    let summary = solve(&mut problem, &Options::default()).unwrap();
    assert!(
        (problem.parameters(x)[0] - 4.0).abs() < 1e-6,
        "{}",
        summary.full_report()
    );
}

#[test]
fn invalid_options_and_shapes_are_named() {
    let mut problem = Problem::new();
    let x = problem.add_parameter_block(&[1.0, 2.0]);
    let err = problem.add_residual(SquareRoot, &[x]).unwrap_err();
    assert!(
        err.to_string()
            .contains("has 2 values, the residual expects 1"),
        "{err}"
    );
    problem
        .add_residual(Difference::new(&[0.0, 0.0]), &[x])
        .unwrap();
    let options = Options {
        gradient_tolerance: -1.0,
        ..Options::default()
    };
    let err = solve(&mut problem, &options).unwrap_err();
    assert!(err.to_string().contains("gradient_tolerance"), "{err}");
}

#[test]
fn dense_and_sparse_schur_agree() {
    let scene = orient_testranges_like_scene();
    let mut costs = Vec::new();
    for ls in [LinearSolverType::DenseSchur, LinearSolverType::SparseSchur] {
        let (mut problem, _) = scene.build_problem().unwrap();
        let summary = solve(
            &mut problem,
            &Options {
                linear_solver: ls,
                ..Options::default()
            },
        )
        .unwrap();
        assert_eq!(summary.linear_solver, ls);
        costs.push(summary.final_cost);
    }
    assert!((costs[0] - costs[1]).abs() <= 1e-9 * costs[0], "{costs:?}");
}

/// A small BAL scene (ba cannot depend on testranges): 6 cameras around 60 points.
fn orient_testranges_like_scene() -> orient_ba::models::bal::BalProblem {
    use orient_ba::models::bal::{BalObservation, BalProblem};
    let mut bal = BalProblem::default();
    for i in 0..6 {
        let a = i as f64 * 0.4;
        let centre = Vector3::new(6.0 * a.cos(), 6.0 * a.sin(), 0.5);
        let r =
            orient_ins::rot_cam_from_map_looking_at(&centre, &Vector3::zeros(), &Vector3::z(), 0.0)
                .unwrap();
        let phi = orient_ins::log_so3(&r);
        let t = -r * centre;
        bal.cameras
            .push([phi.x, phi.y, phi.z, t.x, t.y, t.z, 500.0, 0.0, 0.0]);
    }
    for k in 0..60 {
        let f = k as f64;
        bal.points
            .push([(0.37 * f).sin(), (0.91 * f).cos(), (0.13 * f).sin()]);
    }
    for (pi, p) in bal.points.clone().iter().enumerate() {
        for (ci, c) in bal.cameras.clone().iter().enumerate() {
            let pc = exp_so3(&Vector3::new(c[0], c[1], c[2])) * Vector3::from_column_slice(p)
                + Vector3::new(c[3], c[4], c[5]);
            let noise = 0.3 * ((pi * 7 + ci * 3) as f64).sin();
            bal.observations.push(BalObservation {
                camera: ci,
                point: pi,
                x: -c[6] * pc.x / pc.z + noise,
                y: -c[6] * pc.y / pc.z - noise,
            });
        }
    }
    for p in &mut bal.points {
        p[0] += 0.01;
    }
    bal
}

#[test]
fn covariance_matches_the_inverse_normal_matrix() {
    use orient_ba::{covariance, models::bal::SnavelyReprojection};
    let bal = orient_testranges_like_scene();
    let (mut problem, blocks) = bal.build_problem().unwrap();
    // Fix two cameras (removes the 7-parameter gauge freedom).
    problem.set_block_state(blocks.cameras[0], BlockState::Fixed);
    problem.set_block_state(blocks.cameras[1], BlockState::Fixed);
    solve(&mut problem, &Options::default()).unwrap();
    let q = covariance(&problem).unwrap();

    // Independent: dense J of every free parameter by central differences, Q = (JᵀJ)⁻¹.
    let free: Vec<_> = blocks.cameras[2..]
        .iter()
        .chain(&blocks.points)
        .copied()
        .collect();
    let mut offsets = Vec::new();
    let mut n = 0;
    for &b in &free {
        offsets.push(n);
        n += problem.parameters(b).len();
    }
    let m = 2 * bal.observations.len();
    let mut jac = nalgebra::DMatrix::zeros(m, n);
    for (i, o) in bal.observations.iter().enumerate() {
        let res = SnavelyReprojection {
            observed: [o.x, o.y],
        };
        let cam = problem.parameters(blocks.cameras[o.camera]).to_vec();
        let pt = problem.parameters(blocks.points[o.point]).to_vec();
        let mut jc = [0.0; 18];
        let mut jp = [0.0; 6];
        let mut r = [0.0; 2];
        res.evaluate(
            &[&cam, &pt],
            &mut r,
            Some(&mut [Some(&mut jc[..]), Some(&mut jp[..])]),
        )
        .unwrap();
        if o.camera >= 2 {
            let off = offsets[o.camera - 2];
            for a in 0..2 {
                for k in 0..9 {
                    jac[(2 * i + a, off + k)] = jc[a * 9 + k];
                }
            }
        }
        let off = offsets[bal.cameras.len() - 2 + o.point];
        for a in 0..2 {
            for k in 0..3 {
                jac[(2 * i + a, off + k)] = jp[a * 3 + k];
            }
        }
    }
    let dense = (jac.transpose() * &jac).try_inverse().unwrap();
    for (k, &b) in free.iter().enumerate() {
        let got = q.block(b).unwrap();
        let t = got.nrows();
        let want = dense.view((offsets[k], offsets[k]), (t, t));
        let rel = (&got - want).norm() / want.norm();
        assert!(rel < 1e-6, "block {k}: relative difference {rel:.2e}");
    }
    let cross = q.cross(free[0], free[1]).unwrap();
    let want = dense.view((offsets[0], offsets[1]), (9, 9));
    assert!((&cross - want).norm() / want.norm() < 1e-6);
    assert!(
        q.block(blocks.cameras[0]).is_none(),
        "fixed blocks have no cofactor"
    );
}
