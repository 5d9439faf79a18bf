//! Results do not depend on the number of threads: every reduction runs over fixed chunks in
//! a fixed order, so 1 and 2 threads give bitwise identical estimates.

mod common;

use orient_ba::models::bal::BalProblem;
use orient_ba::{solve, LinearSolverType, Options};
use orient_testranges::bal_scene::BalSceneSpec;

fn solve_with(bal: &BalProblem, threads: usize, linear_solver: LinearSolverType) -> BalProblem {
    let (mut problem, blocks) = bal.build_problem().unwrap();
    let options = Options {
        num_threads: threads,
        linear_solver,
        max_num_iterations: 100,
        ..Options::default()
    };
    let summary = solve(&mut problem, &options).unwrap();
    assert!(
        summary.termination.is_converged(),
        "{}",
        summary.termination
    );
    let mut out = bal.clone();
    out.update_from(&problem, &blocks);
    out
}

fn assert_bitwise_equal(a: &BalProblem, b: &BalProblem) {
    for (ca, cb) in a.cameras.iter().zip(&b.cameras) {
        for (x, y) in ca.iter().zip(cb) {
            assert_eq!(x.to_bits(), y.to_bits(), "camera {ca:?} vs {cb:?}");
        }
    }
    for (pa, pb) in a.points.iter().zip(&b.points) {
        for (x, y) in pa.iter().zip(pb) {
            assert_eq!(x.to_bits(), y.to_bits(), "point {pa:?} vs {pb:?}");
        }
    }
}

#[test]
fn synthetic_scene_one_and_two_threads_identical() {
    let scene = BalSceneSpec::default().generate();
    for ls in [LinearSolverType::DenseSchur, LinearSolverType::SparseSchur] {
        let one = solve_with(&scene.problem, 1, ls);
        let two = solve_with(&scene.problem, 2, ls);
        assert_bitwise_equal(&one, &two);
    }
}

#[test]
fn problem_49_one_and_two_threads_identical() {
    let Some(path) = common::shared_data("bal/problem-49-7776-pre.txt") else {
        return;
    };
    let bal = orient_io::bal::read_bal(&path).unwrap();
    let one = solve_with(&bal, 1, LinearSolverType::SparseSchur);
    let two = solve_with(&bal, 2, LinearSolverType::SparseSchur);
    assert_bitwise_equal(&one, &two);
}
