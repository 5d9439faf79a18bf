//! The progress hooks only observe: `process_with_progress` and `simulate_ins_with_progress`
//! give results equal (bit for bit, `==` on every f64) to `process` and `simulate_ins`, and
//! report each task in order, `done` never decreasing, ending at `done == total`.

use orient_ins::integration::Measurement;
use orient_ins::processing::{process, process_with_progress, ProcessingOptions};
use orient_ins::Progress;
use orient_testranges::ins_simulation::{
    simulate_ins, simulate_ins_with_progress, InsSimulationSpec,
};

/// (task, done, total) of every report.
type Reports = Vec<(String, f64, f64)>;

fn recorder(reports: &mut Reports) -> impl FnMut(Progress<'_>) + '_ {
    |p: Progress<'_>| reports.push((p.task.to_string(), p.done, p.total))
}

/// The tasks in the order they ran, each checked: non-decreasing `done`, last `done == total`.
fn tasks(reports: &Reports) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for (k, (task, done, total)) in reports.iter().enumerate() {
        let next = reports.get(k + 1);
        if names.last() != Some(task) {
            assert!(!names.contains(task), "{task} interleaved: {reports:?}");
            names.push(task.clone());
        }
        match next {
            Some((t, d, _)) if t == task => assert!(d >= done, "{task}: {d} after {done}"),
            _ => assert_eq!(done, total, "{task} does not end at its total"),
        }
    }
    names
}

#[test]
fn hooks_only_observe() {
    let spec = InsSimulationSpec {
        minutes: 5.0,
        ..InsSimulationSpec::default()
    };
    let mut reports = Reports::new();
    let sim = simulate_ins_with_progress(&spec, &mut recorder(&mut reports)).unwrap();
    assert_eq!(tasks(&reports), ["simulating"]);
    let plain = simulate_ins(&spec).unwrap();
    assert!(sim.data.imu == plain.data.imu && sim.data.truth == plain.data.truth);
    assert!(sim.data.gnss == plain.data.gnss);

    let d = &sim.data;
    let imu = &d.imu[1..];
    let measurements: Vec<Measurement> = d.gnss.iter().map(|f| Measurement::Position(*f)).collect();
    let options = ProcessingOptions {
        smooth: true,
        ..ProcessingOptions::default()
    };
    let mut reports = Reports::new();
    let observed = process_with_progress(
        &d.options,
        &d.initial,
        imu,
        &measurements,
        &options,
        &mut recorder(&mut reports),
    )
    .unwrap();
    assert_eq!(tasks(&reports), ["forward filter", "smoother"]);
    let seconds = imu[imu.len() - 1].time - imu[0].time;
    assert_eq!(
        reports[0].2, seconds,
        "the forward filter counts seconds of data"
    );
    let forward = reports.iter().filter(|r| r.0 == "forward filter").count();
    assert!(forward >= 10, "{forward} forward-filter reports");
    let plain = process(&d.options, &d.initial, imu, &measurements, &options).unwrap();
    assert_eq!(observed.epochs.len(), plain.epochs.len());
    assert!(
        observed.epochs == plain.epochs,
        "the hook changed the solution"
    );
    assert!(observed.pass.final_covariance == plain.pass.final_covariance);
}
