//! BAL problems solved to the same final cost as Ceres Solver 2.2 on the same model, options
//! and behind-camera rule (the residual of an observation whose point is behind its camera is
//! zero, as in COLMAP).
//!
//! The Ceres figures come from the peer harness (`benches/peers/bal_vs_ceres.sh FILE
//! --ceres-only --formulation snavely`: pyceres 2.6 / Ceres 2.2.0 with our exact
//! parametrization — 9-vector angle-axis cameras, points eliminated — LM, function / gradient /
//! parameter tolerance 1e-6 / 1e-10 / 1e-8, SPARSE_SCHUR, 1 thread); see BENCHMARKS.md. The
//! default pycolmap formulation (quaternion poses) reaches the same minimum to 1e-6.

mod common;

use orient_ba::{solve, Options, Summary};

fn solve_file(path: &std::path::Path, threads: usize) -> Summary {
    let bal = orient_io::bal::read_bal(path).expect("readable BAL file");
    let (mut problem, _) = bal.build_problem().expect("valid problem");
    let options = Options {
        num_threads: threads,
        max_num_iterations: 100,
        ..Options::default()
    };
    solve(&mut problem, &options).expect("solve")
}

fn assert_matches_ceres(summary: &Summary, ceres_final_cost: f64) {
    let rel = (summary.final_cost - ceres_final_cost).abs() / ceres_final_cost;
    println!(
        "final cost {:.10e}, Ceres {:.10e}, relative difference {rel:.2e}, {} iterations, {}",
        summary.final_cost,
        ceres_final_cost,
        summary.num_iterations(),
        summary.termination
    );
    assert!(
        summary.termination.is_converged(),
        "{}",
        summary.termination
    );
    assert!(rel <= 1e-4, "relative difference {rel:.3e} > 1e-4");
}

#[test]
fn problem_49_matches_ceres() {
    let Some(path) = common::shared_data("bal/problem-49-7776-pre.txt") else {
        return;
    };
    let summary = solve_file(&path, 2);
    // Initial cost with the 31 behind-camera observations zeroed (the harness's --verify).
    assert!(
        (summary.initial_cost - 8.508021e5).abs() < 1.0,
        "{}",
        summary.initial_cost
    );
    assert_matches_ceres(&summary, CERES_PROBLEM_49);
}

#[test]
fn problem_49_shrink_1800_matches_ceres() {
    let Some(path) = common::shared_data("bal/bal-ladybug-problem-49-7776-pre-shrink-1800.txt")
    else {
        return;
    };
    let summary = solve_file(&path, 2);
    assert_matches_ceres(&summary, CERES_SHRINK_1800);
}

#[test]
fn dubrovnik_3_7_parses_and_runs() {
    let Some(path) = common::shared_data("bal/dubrovnik-3-7-pre.txt") else {
        return;
    };
    // Under-determined (3 cameras, 7 points): no value to assert beyond a finite descent.
    let summary = solve_file(&path, 1);
    println!("{}", summary.brief_report());
    assert!(summary.final_cost.is_finite());
    assert!(summary.final_cost <= summary.initial_cost);
    assert!(!matches!(
        summary.termination,
        orient_ba::TerminationReason::Failure(_)
    ));
}

/// Ceres 2.2 final costs; see the module doc.
const CERES_PROBLEM_49: f64 = 1.3308483706175e4;
const CERES_SHRINK_1800: f64 = 2.9452424070881e3;
