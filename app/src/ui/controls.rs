//! The side panel: input, a recorded run, settings, camera switches, live mode and the cell under
//! the pointer.

use std::time::Duration;

use depthgrid::monitor::{CameraState, Unknown, Warning};
use depthgrid::query::{PrincipalView, SecondaryVerdict};

use crate::inputs::Inputs;
use crate::state::{HoveredCell, Inspector, View};

pub fn show(ui: &mut egui::Ui, inspector: &mut Inspector) {
    input(ui, inspector);
    ui.separator();
    recorded_run(ui, inspector);
    if inspector.data.is_none() {
        return;
    }
    ui.separator();
    settings(ui, inspector);
    ui.separator();
    live(ui, inspector);
    if let Some(cell) = &inspector.hovered {
        ui.separator();
        ui.strong("Cell under the pointer");
        hovered_cell(ui, inspector, cell);
    }
}

fn input(ui: &mut egui::Ui, inspector: &mut Inspector) {
    ui.strong("Input");
    if let Some(data) = &inspector.data {
        ui.label(format!("Showing: {}", data.source));
    }
    egui::Grid::new("paths").num_columns(2).show(ui, |ui| {
        for (label, field) in [
            ("rig", &mut inspector.fields.rig),
            ("frames", &mut inspector.fields.frames),
            ("points", &mut inspector.fields.points),
        ] {
            ui.label(label);
            ui.add(egui::TextEdit::singleline(field).desired_width(190.0).hint_text("path"));
            ui.end_row();
        }
    });
    ui.horizontal(|ui| {
        if ui.button("Load").clicked() {
            let inputs = Inputs::load(&inspector.fields.to_paths());
            inspector.set_inputs(inputs);
        }
        if ui.button("Bundled scene").clicked() {
            inspector.set_inputs(Ok(Inputs::bundled()));
        }
    });
}

fn settings(ui: &mut egui::Ui, inspector: &mut Inspector) {
    let Some(data) = &inspector.data else { return };
    let rig = data.map.rig().clone();
    let grid = data.map.grid().clone();
    let i = rig.principal().intrinsics;
    ui.strong("Settings");
    ui.add(egui::Slider::new(&mut inspector.settings.rho, 0.05..=1.0).step_by(0.01).text("rho (m)"));
    ui.add(egui::Slider::new(&mut inspector.settings.row_gy, 0..=i.height - 1).text("row slice gy"));
    ui.add(egui::Slider::new(&mut inspector.settings.depth_gd, 0..=grid.cells() - 1).text("depth slice gd"));
    let gd = inspector.settings.depth_gd;
    ui.label(format!("depth cell {gd}: {:.3}–{:.3} m", grid.near(gd), grid.far(gd)));
    ui.add_space(4.0);
    ui.label(format!("Principal camera: {}", rig.principal().name));
    if rig.secondaries().is_empty() {
        ui.label("No secondary camera: all gray area is an obstacle.");
    }
    for (s, camera) in rig.secondaries().iter().enumerate() {
        let mut enabled = inspector.secondary_enabled(s);
        if ui.checkbox(&mut enabled, format!("use {}", camera.name)).changed() {
            inspector.set_secondary_enabled(s, enabled);
        }
    }
}

/// Loads a recorded avoidance run and shows it in the run view.
fn recorded_run(ui: &mut egui::Ui, inspector: &mut Inspector) {
    ui.strong("Recorded run");
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut inspector.fields.run).desired_width(150.0).hint_text("avoid.csv"));
        if ui.button("Play").clicked() {
            let path = std::path::PathBuf::from(inspector.fields.run.trim());
            if let Ok(playback) = inspector.open_run(&path) {
                playback.play();
                inspector.view = View::Run;
            }
        }
    });
    if let Some(e) = &inspector.run_error {
        ui.colored_label(egui::Color32::from_rgb(230, 60, 50), e);
    }
}

fn live(ui: &mut egui::Ui, inspector: &mut Inspector) {
    ui.strong("Live");
    let mut on = inspector.live.is_some();
    if ui.checkbox(&mut on, "animate the bundled scene").changed() {
        if on {
            inspector.start_live(Some(ui.ctx().clone()));
        } else {
            inspector.stop_live();
        }
    }
    if inspector.live.is_none() {
        return;
    }
    let mut max_age_ms = inspector.live_max_age.as_secs_f64() * 1e3;
    let slider = egui::Slider::new(&mut max_age_ms, 20.0..=1000.0).step_by(10.0).text("max age (ms)");
    if ui.add(slider).on_hover_text("every camera's maximum age; changing it restarts live mode").changed() {
        inspector.live_max_age = Duration::from_secs_f64(max_age_ms / 1e3);
        if inspector.live.is_some() {
            inspector.stop_live();
            inspector.start_live(Some(ui.ctx().clone()));
        }
    }
    let Some(live) = &inspector.live else { return };
    let mut paused = live.paused();
    if ui.checkbox(&mut paused, "pause the cameras").changed() {
        live.set_paused(paused);
    }
    if paused {
        ui.label("Paused: the cameras submit nothing; the joints and the queries go on. Past its max age a camera is stale, and a stale principal makes every point unknown.");
    }
    let Some(latest) = &live.latest else {
        ui.label("waiting for the first answer");
        return;
    };
    let a = &latest.answer;
    let ms = |d: Duration| format!("{:.1} ms", d.as_secs_f64() * 1e3);
    match a.unknown {
        None => {
            ui.label(format!("status: evaluated ({} points)", a.points.len()));
        }
        Some(Unknown::NoFrame) => {
            ui.colored_label(UNKNOWN, "status: unknown (no frame processed yet)");
        }
        Some(Unknown::PrincipalStale { age, max_age }) => {
            ui.colored_label(
                UNKNOWN,
                format!("status: unknown (principal image {} old, max {})", ms(age), ms(max_age)),
            );
        }
    }
    let rig = live.monitor().map().rig();
    egui::Grid::new("live cameras").num_columns(4).striped(true).show(ui, |ui| {
        for h in ["camera", "image", "age", "joints age"] {
            ui.strong(h);
        }
        ui.end_row();
        for (k, (camera, status)) in rig.cameras.iter().zip(&a.cameras).enumerate() {
            let input = a.frame.as_ref().and_then(|f| f.cameras.get(k));
            let state = match status.state {
                CameraState::Fresh => "fresh",
                CameraState::Stale => "stale",
                CameraState::Missing => "missing",
            };
            let name = format!("{}: {state}", camera.name);
            if status.state == CameraState::Fresh {
                ui.label(name);
            } else {
                ui.colored_label(UNKNOWN, name);
            }
            ui.label(input.and_then(|c| c.seq).map_or("none".into(), |seq| format!("#{seq}")));
            ui.label(status.age.map_or("-".into(), |age| format!("{} old", ms(age))));
            ui.label(status.joints_age.map_or("-".into(), ms));
            ui.end_row();
        }
    });
    for k in 0..rig.cameras.len() {
        let activity = live.camera_activity(k);
        let hz = live.source().camera_hz(k);
        let rate = activity.rate().map_or("-".into(), |r| format!("{r:.1} Hz"));
        ui.label(format!("{}: {} images, {rate} (source {hz:.0} Hz)", rig.cameras[k].name, activity.submitted));
        if let Some(render) = activity.render_time.filter(|r| r.as_secs_f64() * hz > 1.0) {
            ui.label(format!(
                "{}: a render takes {}, longer than a frame at {hz:.0} Hz: the camera delivers less often",
                rig.cameras[k].name,
                ms(render)
            ));
        }
        if let Some(e) = &activity.error {
            ui.label(format!("{}: {e}", rig.cameras[k].name));
        }
    }
    for w in &a.warnings {
        ui.label(warning_text(w));
    }
    if let Some(e) = live.query_error() {
        ui.colored_label(UNKNOWN, format!("query refused: {e}"));
    }
    let points = latest.points.len();
    match (live.query_time.per_second(), live.query_time.mean()) {
        (Some(rate), Some(mean)) => {
            ui.label(format!("query rate: {rate:.0} cycles/s ({} for {points} points)", ms(mean)));
        }
        _ => {
            ui.label(format!("query rate: - (query times of 0 on this clock; {points} points)"));
        }
    }
    if let Some(per_s) = live.answer_interval.per_second() {
        ui.label(format!("answers shown: {per_s:.0} per second"));
    }
    match live.frame_to_answer.median() {
        Some(median) => {
            ui.label(format!("frame to answer: {} median of {}", ms(median), live.frame_to_answer.len()));
        }
        None => {
            ui.label("frame to answer: -");
        }
    }
    ui.label(format!("t = {:.2} s, answer at {:.3} s on the clock", latest.t, a.at.as_secs_f64()));
}

/// The colour of unknown and stale.
const UNKNOWN: egui::Color32 = egui::Color32::from_rgb(230, 120, 40);

fn warning_text(w: &Warning) -> String {
    match w {
        Warning::SecondaryAbstains { camera, .. } => format!("{camera} abstains (clears and confirms nothing)"),
        Warning::FewValidPixels { camera, valid_fraction } => {
            format!("{camera}: only {:.0} % valid pixels", valid_fraction * 100.0)
        }
        Warning::RobotWithheld { camera, reason } => format!("{camera}: robot withheld ({reason})"),
        Warning::WorkerStopped => "the monitor's worker has stopped".into(),
    }
}

/// The library's account of one cell: indices, depth span and each camera's verdict.
pub fn hovered_cell(ui: &mut egui::Ui, inspector: &Inspector, cell: &HoveredCell) {
    let Some(data) = &inspector.data else { return };
    let rig = data.map.rig();
    ui.label(format!("cell (gx, gy, gd) = ({}, {}, {})", cell.gx, cell.gy, cell.gd));
    ui.label(format!("depth {:.3}–{:.3} m in {}", cell.near, cell.far, rig.principal().name));
    let principal = match cell.state.principal {
        PrincipalView::Free => "free (in front of the measured surface)",
        PrincipalView::Surface => "the measured surface",
        PrincipalView::Robot => "the robot",
        PrincipalView::Gray => "gray area (hidden or unknown)",
    };
    ui.label(format!("{}: {principal}", rig.principal().name));
    for (s, camera) in rig.secondaries().iter().enumerate() {
        let verdict = match cell.state.verdicts.get(s).copied().flatten() {
            Some(SecondaryVerdict::Clears) => "clears it (sees beyond it)".to_string(),
            Some(SecondaryVerdict::Confirms) => "confirms it".to_string(),
            Some(SecondaryVerdict::NotSeen) => "does not see all of it".to_string(),
            None if !inspector.secondary_enabled(s) => "switched off".to_string(),
            None => "not asked (the cell is not gray)".to_string(),
        };
        ui.label(format!("{}: {verdict}", camera.name));
        if let Some(Some(fp)) = cell.footprints.get(s) {
            ui.label(format!(
                "    pixels x {}..={}, y {}..={}, depth {:.3}–{:.3} m",
                fp.x0, fp.x1, fp.y0, fp.y1, fp.d_start, fp.d_end
            ));
        }
    }
    ui.label(if cell.state.obstacle { "obstacle: yes" } else { "obstacle: no" });
}
