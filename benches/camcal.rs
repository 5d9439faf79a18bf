//! camcal self-calibration end to end: read the DBAT script project, initial values by
//! resection and intersection, the bundle adjustment with covariance. Issue 3 asks ≤ 0.2 s.
//!
//! Run: `cargo bench --bench camcal`. Reads `../shared/data/dbat/script/camcaldemo`
//! (`ORIENT_SHARED_DATA` overrides the folder).

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use orient_ba::Options;
use orient_calib::{bootstrap, NetworkOptions};

fn bench(c: &mut Criterion) {
    let root = std::env::var_os("ORIENT_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let xml = root.join("dbat/script/camcaldemo/camcaldemo.xml");
    if !xml.is_file() {
        eprintln!("skipped: {} not found", xml.display());
        return;
    }
    let options = Options {
        max_num_iterations: 100,
        function_tolerance: 1e-12,
        parameter_tolerance: 1e-12,
        ..Options::default()
    };
    c.bench_function("camcal/end_to_end", |b| {
        b.iter(|| {
            let script = orient_io::dbat::read_dbat_script(&xml).expect("script");
            let mut net = script.to_network().expect("network").network;
            bootstrap(&mut net, &NetworkOptions::default()).expect("initial values");
            net.adjust(&options).expect("adjustment").sigma0
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
