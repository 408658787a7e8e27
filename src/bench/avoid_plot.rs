//! The simulated avoidance run as a PNG in the manner of the paper's Fig. 15: on top the distance
//! `D` of each control point over time (metres, a clear point drawn at `rho`), below the end
//! effector's repulsive speed (m/s) and the exact distance between the arm's and the person's
//! surfaces (metres). Same font and encoder as the bench's plot. Lines one pixel wide: plotters
//! joins wider ones with miters, which spike far past the axes at the runs' sudden jumps.

use plotters::prelude::*;

use super::plot::{DrawResult, FONT, encode_png, register_font};
use crate::scene::avoid::Run;

/// Size of the plot (pixels).
pub const SIZE: (u32, u32) = (1200, 800);

/// The run's plot as PNG bytes; `rho` (metres) is where a clear point is drawn.
pub fn avoid_png(run: &Run, rho: f64) -> Vec<u8> {
    register_font();
    let (w, h) = SIZE;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    let end = run.ticks.last().map_or(1.0, |t| t.t).max(1e-3);
    let drawn = (|| -> DrawResult<()> {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled("depthgrid demo --avoid: the control points' distances and the reaction", (FONT, 22))?;
        let (top, bottom) = root.split_vertically(h * 11 / 20);

        let mut chart = ChartBuilder::on(&top)
            .caption("distance D of each control point (m; clear = rho)", (FONT, 16))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..end, 0.0..rho * 1.05)?;
        chart.configure_mesh().x_desc("s").y_desc("m").label_style((FONT, 12)).draw()?;
        for (k, id) in run.point_ids.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let line = run.ticks.iter().map(|t| (t.t, t.distances[k].min(rho)));
            chart
                .draw_series(LineSeries::new(line, color.stroke_width(1)))?
                .label(id.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .label_font((FONT, 12))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;

        let top_speed = run.ticks.iter().map(|t| t.repulsion).fold(0.0, f64::max).max(0.1);
        let surface = |t: &crate::scene::avoid::Tick| t.surface_distance.min(1.0);
        let mut chart = ChartBuilder::on(&bottom)
            .caption("repulsive speed of the end effector (m/s) and arm-to-person surface distance (m)", (FONT, 16))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..end, 0.0..top_speed.max(1.0) * 1.05)?;
        chart.configure_mesh().x_desc("s").label_style((FONT, 12)).draw()?;
        let red = RED.to_rgba();
        chart
            .draw_series(LineSeries::new(run.ticks.iter().map(|t| (t.t, t.repulsion)), red.stroke_width(1)))?
            .label("repulsive speed (m/s)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(3)));
        let blue = BLUE.to_rgba();
        chart
            .draw_series(LineSeries::new(run.ticks.iter().map(|t| (t.t, surface(t))), blue.stroke_width(1)))?
            .label("surface distance (m, up to 1)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(3)));
        let black = BLACK.to_rgba();
        chart
            .draw_series(LineSeries::new(
                run.ticks.iter().map(|t| (t.t, if t.stopped { 0.05 } else { 0.0 })),
                black.stroke_width(1),
            ))?
            .label("stopped (0.05)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], black.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 12))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    })();
    // Drawing into memory with a registered font cannot fail but for a bug.
    drawn.expect("drawing the plot into memory");
    encode_png(w, h, &rgb)
}
