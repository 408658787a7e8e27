//! The inspector's binary: parses the command line and runs [`depthgrid_inspector`].

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use clap::Parser;
use depthgrid_inspector::args::Args;
use depthgrid_inspector::clock::ManualClock;
use depthgrid_inspector::{Inspector, View, app, screenshot};

fn main() -> ExitCode {
    let args = Args::parse();
    let name = args.view.as_deref().unwrap_or(if args.play.is_some() { "run" } else { "principal" });
    let Some(view) = View::from_name(name) else {
        let names: Vec<&str> = View::ALL.iter().map(|v| v.name()).collect();
        eprintln!("depthgrid-inspector: unknown --view `{name}`: expected one of {}", names.join(", "));
        return ExitCode::FAILURE;
    };
    let mut inspector = Inspector::from_paths(&args.input_paths());
    inspector.view = view;
    if let Some(path) = &args.play {
        match inspector.open_run(path) {
            Ok(playback) => {
                if let Some(t) = args.play_at {
                    let (start, end) = playback.span();
                    playback.t = t.clamp(start, end);
                }
            }
            Err(e) => {
                eprintln!("depthgrid-inspector: --play: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    if let Some(t) = args.live {
        inspector.live_start_t = t;
        if args.screenshot.is_some() {
            // The first frame at t, on a clock stepped by hand, cameras paused: the same picture every time.
            let clock = ManualClock::new(Duration::ZERO);
            inspector.clock = Arc::new(clock.clone());
            inspector.start_live(None);
            if !inspector.step_live_to_first_frame(&clock, Duration::from_secs(120)) {
                eprintln!("depthgrid-inspector: live mode gave no answer within 120 s");
                return ExitCode::FAILURE;
            }
            if let Some(live) = &inspector.live {
                live.set_paused(true);
            }
        } else {
            inspector.start_live(None);
        }
    }
    let Some(path) = &args.screenshot else {
        return match app::run(inspector) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("depthgrid-inspector: {e}");
                ExitCode::FAILURE
            }
        };
    };
    let size = match args.window_size() {
        Ok(size) => size,
        Err(e) => {
            eprintln!("depthgrid-inspector: {e}");
            return ExitCode::FAILURE;
        }
    };
    if inspector.view == View::Calibration && inspector.live.is_none() {
        inspector.wait_for_calibration(Duration::from_secs(120));
    }
    match screenshot::save(inspector, size, path) {
        Ok(()) => {
            println!("{}", path.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("depthgrid-inspector: screenshot: {e}");
            ExitCode::FAILURE
        }
    }
}
