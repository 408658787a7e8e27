//! The bench's stream run: its JSON fields, in the report and from `depthgrid bench
//! --stream-only`, with plausible values. Speed is not asserted.

use std::time::Duration;

use depthgrid::bench::stream::{Percentiles, StreamConfig, run};
use depthgrid::bench::{BenchConfig, run_config};
use depthgrid::engine::Target;

/// The fields the issue names, all there and consistent.
fn check_stream_json(stream: &serde_json::Value) {
    let f = |key: &str| stream[key].as_f64().unwrap_or_else(|| panic!("`{key}` in {stream}"));
    assert!(f("cycles_per_s") > 0.0);
    assert!(f("cycle_p99_ms") > 0.0 && f("cycle_p99_ms") <= f("cycle_max_ms"));
    assert!(f("cycle_median_ms") <= f("cycle_p99_ms"));
    let latency = &stream["frame_to_answer_ms"];
    let (median, p99) = (latency["median"].as_f64().unwrap(), latency["p99"].as_f64().unwrap());
    assert!(median > 0.0 && median <= p99, "{latency}");
    assert!(latency["count"].as_u64().unwrap() > 0);
    assert!(stream["unknown_answers"].as_u64().is_some());
    assert_eq!(stream["goals"].as_array().unwrap().len(), 3);
}

#[test]
fn the_stream_run_reports_its_fields() {
    let config = StreamConfig { size: (64, 48), duration: Duration::from_millis(800), ..StreamConfig::bundled(0.8) };
    let report = run(&config, &Target::Cpu).expect("the stream runs");
    assert_eq!((report.cameras, report.width, report.height, report.points), (2, 64, 48, 9));
    // At 30 Hz for 0.8 s each camera gets some 24 images in; frames are built from the principal's.
    assert!(report.frames_built >= 10, "{report:?}");
    assert!(report.frame_to_answer_ms.count >= 10 && report.secondary_frame_to_answer_ms.count >= 10, "{report:?}");
    assert!(report.markdown().contains("| stream: p99 cycle | <= 1 ms |"));
    check_stream_json(&serde_json::to_value(&report).unwrap());
}

#[test]
fn the_bench_report_carries_the_stream() {
    let config = BenchConfig {
        cameras: vec![2],
        points: vec![3],
        rhos: vec![0.4],
        resolutions: vec![(64, 48)],
        ..BenchConfig::smoke()
    };
    let report = run_config(&config, &[Target::Cpu]).expect("the bench runs");
    let json: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
    check_stream_json(&json["stream"]);
    assert!(report.markdown().contains("Stream (the monitor)"));
    let without = run_config(&BenchConfig { stream: None, ..config }, &[Target::Cpu]).unwrap();
    assert!(serde_json::from_str::<serde_json::Value>(&without.to_json()).unwrap().get("stream").is_none());
}

#[test]
fn percentiles_are_nearest_rank() {
    let p = Percentiles::of((1..=200).map(f64::from).rev().collect());
    assert_eq!((p.median, p.p99, p.max, p.count), (100.0, 198.0, 200.0, 200));
    assert_eq!(Percentiles::of(vec![]), Percentiles::default());
    assert_eq!(Percentiles::of(vec![3.0]).p99, 3.0);
}

#[test]
fn the_cli_runs_the_stream_alone() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_depthgrid"))
        .args(["bench", "--stream-only", "--quick", "--json"])
        .env("NODEVICE_SELECT", "1")
        .output()
        .expect("depthgrid runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    check_stream_json(&json["stream"]);
    assert_eq!((json["stream"]["width"].as_u64(), json["stream"]["cameras"].as_u64()), (Some(640), Some(2)));
}
