//! One Levenberg–Marquardt iteration on BAL problem-49 (49 cameras, 7776 points, 31843
//! observations), split into its four phases so each part's share is visible:
//!
//! * `jacobian_evaluation` — residuals, Jacobians, gradient and diagonal (`Engine::linearize`);
//! * `schur_reduction` — V⁻¹, W, Y and the reduced camera system S (`Engine::reduce`);
//! * `factorization/{dense,sparse}` — numeric Cholesky of S (441 × 441);
//! * `back_substitution` — reduced solve and point recovery.
//!
//! Run: `cargo bench --bench bal_iteration` (2 threads; `ORIENT_BENCH_THREADS=1` for one). Reads `../shared/data/bal/problem-49-7776-pre.txt`
//! (`ORIENT_SHARED_DATA` overrides the folder); without it, the synthetic demo scene is used.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use orient_ba::models::bal::BalProblem;
use orient_ba::{Engine, LinearSolverType};

fn load() -> (BalProblem, String) {
    let root = std::env::var_os("ORIENT_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let path = root.join("bal/problem-49-7776-pre.txt");
    match orient_io::bal::read_bal(&path) {
        Ok(p) => (p, "problem-49".into()),
        Err(e) => {
            eprintln!("{e}; benchmarking the synthetic demo scene instead");
            (
                orient_testranges::bal_scene::BalSceneSpec::default()
                    .generate()
                    .problem,
                "demo-scene".into(),
            )
        }
    }
}

fn bench(c: &mut Criterion) {
    let threads: usize = std::env::var("ORIENT_BENCH_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let (bal, name) = load();
    let (problem, _) = bal.build_problem().expect("valid problem");
    let mut group = c.benchmark_group(format!("lm_iteration/{name}/threads={threads}"));
    {
        for kind in [LinearSolverType::DenseSchur, LinearSolverType::SparseSchur] {
            let mut engine = Engine::new(&problem, kind, 1000).expect("engine");
            pool.install(|| engine.linearize().expect("evaluable"));
            engine.set_trust_region_radius(1e4);
            if kind == LinearSolverType::DenseSchur {
                group.bench_function("jacobian_evaluation", |b| {
                    b.iter(|| pool.install(|| engine.linearize().expect("evaluable")))
                });
                group.bench_function("schur_reduction", |b| {
                    b.iter(|| pool.install(|| engine.reduce()))
                });
            }
            assert!(pool.install(|| engine.reduce()));
            let label = if kind == LinearSolverType::DenseSchur {
                "factorization/dense"
            } else {
                "factorization/sparse"
            };
            group.bench_function(label, |b| {
                b.iter(|| assert!(pool.install(|| engine.factorize())))
            });
            if kind == LinearSolverType::SparseSchur {
                group.bench_function("back_substitution", |b| {
                    b.iter(|| pool.install(|| engine.back_substitute()))
                });
            }
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
