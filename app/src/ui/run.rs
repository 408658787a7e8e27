//! A recorded avoidance run played back: the control points' distances and the arm-to-person
//! surface distance over time (top), the end effector's repulsive speed (bottom), as in the
//! paper's Fig. 15, with a cursor at the playback time and the values there.

use egui::{Color32, Pos2, Rect, Sense, Stroke, pos2, vec2};

use crate::playback::Playback;
use crate::state::Inspector;
use crate::ui::image;

/// One colour per control point, the end effector (last) drawn thicker.
const POINT_COLOURS: [Color32; 9] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(214, 39, 40),
    Color32::from_rgb(148, 103, 189),
    Color32::from_rgb(140, 86, 75),
    Color32::from_rgb(227, 119, 194),
    Color32::from_rgb(188, 189, 34),
    Color32::from_rgb(23, 190, 207),
];
const SURFACE: Color32 = Color32::from_gray(200);
const REPULSION: Color32 = Color32::from_rgb(240, 200, 40);
const CURSOR: Color32 = Color32::from_rgb(235, 60, 50);

fn point_colour(k: usize) -> Color32 {
    POINT_COLOURS[k % POINT_COLOURS.len()]
}

pub fn show(ui: &mut egui::Ui, inspector: &mut Inspector) {
    let now = inspector.clock.now();
    let Some(playback) = &mut inspector.playback else {
        ui.label(
            "No recorded run: `depthgrid demo --avoid` writes avoid/avoid.csv; load it on the left or with --play.",
        );
        return;
    };
    playback.advance(now);
    if playback.playing {
        ui.ctx().request_repaint_after(std::time::Duration::from_millis(16));
    }
    let (start, end) = playback.span();
    ui.label(format!("{}: {} ticks, {:.2}–{:.2} s", playback.source, playback.run.ticks.len(), start, end));
    ui.horizontal(|ui| {
        if playback.playing {
            if ui.button("Pause").clicked() {
                playback.playing = false;
            }
        } else if ui.button("Play").clicked() {
            playback.play();
        }
        egui::ComboBox::from_label("speed").selected_text(format!("{}×", playback.speed)).show_ui(ui, |ui| {
            for speed in [0.1, 0.25, 0.5, 1.0, 2.0] {
                ui.selectable_value(&mut playback.speed, speed, format!("{speed}×"));
            }
        });
        ui.add(egui::Slider::new(&mut playback.t, start..=end.max(start + 1e-3)).text("t (s)").fixed_decimals(3));
    });
    let width = ui.available_width().clamp(300.0, 1600.0);
    distances_plot(ui, playback, width);
    repulsion_plot(ui, playback, width);
    values(ui, playback);
}

/// Plot geometry: data `(t, y)` to screen.
struct Axes {
    rect: Rect,
    t: (f64, f64),
    y_top: f64,
}

impl Axes {
    fn at(&self, t: f64, y: f64) -> Pos2 {
        let fx = ((t - self.t.0) / (self.t.1 - self.t.0).max(1e-9)) as f32;
        let fy = (y.clamp(0.0, self.y_top) / self.y_top) as f32;
        pos2(self.rect.left() + fx * self.rect.width(), self.rect.bottom() - fy * self.rect.height())
    }

    /// A series drawn one value per screen column: its smallest there (the nearest obstacle a
    /// column's ticks reported), broken where it is not finite (a clear point).
    fn series(&self, painter: &egui::Painter, playback: &Playback, value: impl Fn(usize) -> f64, stroke: Stroke) {
        let columns = self.rect.width().max(1.0) as usize;
        let ticks = &playback.run.ticks;
        let mut line: Vec<Pos2> = Vec::new();
        let mut i = 0;
        for c in 0..columns {
            let t1 = self.t.0 + (self.t.1 - self.t.0) * (c + 1) as f64 / columns as f64;
            let mut least = f64::INFINITY;
            while i < ticks.len() && (ticks[i].t <= t1 || c + 1 == columns) {
                least = least.min(value(i));
                i += 1;
            }
            let t_mid = self.t.0 + (self.t.1 - self.t.0) * (c as f64 + 0.5) / columns as f64;
            if least.is_finite() {
                line.push(self.at(t_mid, least));
            } else if !line.is_empty() {
                painter.add(egui::Shape::line(std::mem::take(&mut line), stroke));
            }
        }
        if !line.is_empty() {
            painter.add(egui::Shape::line(line, stroke));
        }
    }

    fn frame(&self, painter: &egui::Painter, label: &str, unit: &str, cursor: f64) {
        let text = Color32::from_gray(190);
        painter.rect_stroke(self.rect, 0.0, Stroke::new(1.0, Color32::from_gray(90)), egui::StrokeKind::Inside);
        for k in 1..4 {
            let y = self.y_top * k as f64 / 4.0;
            let p = self.at(self.t.0, y);
            painter.line_segment([p, pos2(self.rect.right(), p.y)], Stroke::new(1.0, Color32::from_gray(55)));
            painter.text(p - vec2(4.0, 0.0), egui::Align2::RIGHT_CENTER, format!("{y:.2}"), Default::default(), text);
        }
        painter.text(
            self.rect.left_top() + vec2(6.0, 4.0),
            egui::Align2::LEFT_TOP,
            format!("{label} ({unit}), top {:.2}", self.y_top),
            Default::default(),
            text,
        );
        let x = self.at(cursor, 0.0).x;
        painter.line_segment([pos2(x, self.rect.top()), pos2(x, self.rect.bottom())], Stroke::new(1.5, CURSOR));
    }
}

/// The plot area below the widgets so far, `height` points high, with room for the axis labels.
fn plot_area(ui: &mut egui::Ui, width: f32, height: f32) -> (Rect, egui::Painter) {
    let (rect, painter) = ui.allocate_painter(vec2(width, height), Sense::hover());
    (Rect::from_min_max(rect.rect.min + vec2(40.0, 4.0), rect.rect.max - vec2(8.0, 4.0)), painter)
}

/// A plot's top: the next tenth above `largest` with 10 % headroom, so a line at its largest
/// stays off the frame.
fn nice_top(largest: f64) -> f64 {
    ((largest * 1.1 * 10.0).ceil() / 10.0).max(0.1)
}

fn distances_plot(ui: &mut egui::Ui, playback: &Playback, width: f32) {
    let run = &playback.run;
    let points = run.ticks.iter().flat_map(|t| t.distances.iter().copied()).filter(|d| d.is_finite());
    // Up to the farthest point distance or the surfaces' distance within 1 m, whichever is more.
    let surfaces = run.ticks.iter().map(|t| t.surface_distance.min(1.0));
    let y_top = nice_top(points.chain(surfaces).fold(0.0, f64::max));
    let (rect, painter) = plot_area(ui, width, 260.0);
    let axes = Axes { rect, t: playback.span(), y_top };
    axes.series(&painter, playback, |i| run.ticks[i].surface_distance, Stroke::new(1.0, SURFACE));
    for k in 0..run.point_ids.len() {
        let width = if k + 1 == run.point_ids.len() { 2.0 } else { 1.0 };
        axes.series(&painter, playback, |i| run.ticks[i].distances[k], Stroke::new(width, point_colour(k)));
    }
    axes.frame(&painter, "distance D", "m", playback.t);
    let mut entries: Vec<(Color32, String)> =
        run.point_ids.iter().enumerate().map(|(k, id)| (point_colour(k), id.clone())).collect();
    entries.push((SURFACE, "arm–person surfaces (exact)".into()));
    image::legend(ui, &entries);
}

fn repulsion_plot(ui: &mut egui::Ui, playback: &Playback, width: f32) {
    let run = &playback.run;
    let y_top = nice_top(run.ticks.iter().map(|t| t.repulsion).fold(0.0, f64::max));
    let (rect, painter) = plot_area(ui, width, 120.0);
    let axes = Axes { rect, t: playback.span(), y_top };
    axes.series(&painter, playback, |i| run.ticks[i].repulsion, Stroke::new(1.5, REPULSION));
    axes.frame(&painter, "end effector's repulsive speed", "m/s", playback.t);
}

fn values(ui: &mut egui::Ui, playback: &Playback) {
    let tick = playback.tick();
    ui.label(format!(
        "t = {:.3} s: repulsion {:.3} m/s, tracking error {:.1} mm, arm–person {:.3} m, query {:.2} ms, {} frames{}",
        tick.t,
        tick.repulsion,
        tick.tracking_error * 1e3,
        tick.surface_distance,
        tick.query_ms,
        tick.frames,
        if tick.stopped { ", stopped" } else { "" }
    ));
    egui::Grid::new("run_values").num_columns(playback.run.point_ids.len()).show(ui, |ui| {
        for (k, id) in playback.run.point_ids.iter().enumerate() {
            ui.colored_label(point_colour(k), id);
        }
        ui.end_row();
        for d in &tick.distances {
            ui.label(if d.is_finite() { format!("{d:.3} m") } else { "clear".into() });
        }
        ui.end_row();
    });
}
