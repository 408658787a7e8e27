//! The scaling curves as a PNG: one panel per sweep (median ms per frame on a log axis against
//! cameras, control points, rho, image size), one line per implementation. Drawn with plotters
//! and an embedded font (egui's Ubuntu Light), so no system font is needed.

use std::sync::Once;

use plotters::prelude::*;

use super::report::{CaseResult, Report, Sweep};

/// Size of the plot (pixels).
pub const SIZE: (u32, u32) = (1200, 860);

pub(crate) const FONT: &str = "sans-serif";

/// A curve: its name and `(x, ms)` points.
struct Series {
    name: String,
    points: Vec<(f64, f64)>,
}

fn x_of(sweep: Sweep, c: &CaseResult) -> f64 {
    match sweep {
        Sweep::Cameras => c.cameras as f64,
        Sweep::Points => c.points as f64,
        Sweep::Rho => c.rho,
        Sweep::Resolution => (c.width * c.height) as f64 / 1e6,
    }
}

fn series(report: &Report, sweep: Sweep) -> Vec<Series> {
    let cases: Vec<_> = report.cases.iter().filter(|c| c.sweep == sweep).collect();
    let Some(first) = cases.first() else { return Vec::new() };
    let mut out = Vec::new();
    for t in &first.cycles {
        for (what, warm) in [("warm", true), ("new frame", false)] {
            // A backend may skip a case (a software GPU adapter past its point limit).
            let points = cases
                .iter()
                .filter_map(|c| {
                    let t = c.cycles.iter().find(|o| o.backend == t.backend)?;
                    Some((x_of(sweep, c), if warm { t.warm.median_ms } else { t.new_frame.median_ms }))
                })
                .collect();
            out.push(Series { name: format!("{} {what}", t.backend), points });
        }
    }
    for name in report.baseline_names() {
        let points = cases
            .iter()
            .map(|c| (x_of(sweep, c), c.baseline(&name).map_or(f64::NAN, |b| c.baselines[b].total_ms)))
            .collect();
        out.push(Series { name, points });
    }
    out
}

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is a constant of the build: failing to read it is a bug, not an input error.
        let loaded = plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
        assert!(loaded.is_ok(), "the embedded plot font does not load");
    });
}

pub(crate) type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

fn panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    sweep: Sweep,
    series: &[Series],
) -> DrawResult<()> {
    let finite = |v: &f64| v.is_finite() && *v > 0.0;
    let values: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).filter(finite).collect();
    let xs: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).filter(|x| x.is_finite()).collect();
    if values.is_empty() || xs.is_empty() {
        area.titled(&format!("{title}: not measured"), (FONT, 18))?;
        return Ok(());
    }
    let lo = 10f64.powf(values.iter().copied().fold(f64::INFINITY, f64::min).log10().floor());
    let hi = 10f64.powf(values.iter().copied().fold(f64::NEG_INFINITY, f64::max).log10().ceil()).max(lo * 10.0);
    let (mut x0, mut x1) =
        (xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    if x1 - x0 < 1e-12 {
        (x0, x1) = (x0 - 1.0, x1 + 1.0);
    }
    let mut chart = ChartBuilder::on(area);
    chart.caption(title, (FONT, 18)).margin(8).x_label_area_size(32).y_label_area_size(56);
    if sweep == Sweep::Points {
        let mut c = chart.build_cartesian_2d((x0..x1).log_scale(), (lo..hi).log_scale())?;
        c.configure_mesh().y_desc("ms").label_style((FONT, 12)).draw()?;
        draw_series(&mut c, series)
    } else {
        let mut c = chart.build_cartesian_2d(x0..x1, (lo..hi).log_scale())?;
        c.configure_mesh().y_desc("ms").label_style((FONT, 12)).draw()?;
        draw_series(&mut c, series)
    }
}

fn draw_series<'a, X>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, LogCoord<f64>>>,
    series: &[Series],
) -> DrawResult<()>
where
    X: Ranged<ValueType = f64>,
{
    for (n, s) in series.iter().enumerate() {
        let color = Palette99::pick(n).to_rgba();
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| p.1.is_finite() && p.1 > 0.0).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 12))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// The four sweeps' panels, as PNG bytes.
pub fn scaling_png(report: &Report) -> Vec<u8> {
    register_font();
    let (w, h) = SIZE;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    let titles = [
        (Sweep::Cameras, "cameras"),
        (Sweep::Points, "control points"),
        (Sweep::Rho, "rho (m)"),
        (Sweep::Resolution, "image size (megapixels)"),
    ];
    let drawn = (|| -> DrawResult<()> {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(&format!("depthgrid bench ({}): median ms per frame", report.config), (FONT, 22))?;
        for (area, (sweep, title)) in root.split_evenly((2, 2)).iter().zip(titles) {
            panel(area, title, sweep, &series(report, sweep))?;
        }
        root.present()?;
        Ok(())
    })();
    // Drawing into memory with a registered font cannot fail but for a bug.
    drawn.expect("drawing the plot into memory");
    encode_png(w, h, &rgb)
}

pub(crate) fn encode_png(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().expect("writing to memory");
    writer.write_image_data(rgb).expect("writing to memory");
    writer.finish().expect("writing to memory");
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::machine::Machine;
    use crate::bench::report::{CaseResult, CycleTiming};
    use crate::bench::timing::Timing;

    /// A backend that skipped a case (a software GPU adapter past its point limit) has one point
    /// fewer in its series, and the others keep every point.
    #[test]
    fn a_backend_missing_from_a_case_is_left_out_of_that_point() {
        let timing = |ms: f64| Timing { median_ms: ms, runs: 1 };
        let cycle = |backend: &str, ms: f64| CycleTiming {
            backend: backend.into(),
            warm: timing(ms),
            new_frame: timing(2.0 * ms),
            stages: Vec::new(),
        };
        let case = |points: usize, cycles: Vec<CycleTiming>| CaseResult {
            sweep: Sweep::Points,
            cameras: 2,
            width: 640,
            height: 480,
            points,
            points_source: "sampled".into(),
            rho: 0.4,
            cycles,
            baselines: Vec::new(),
            within_rho: Default::default(),
        };
        let machine = Machine { cpu: "test".into(), cores: 2, memory_gib: None, date: "2026-12-23".into() };
        let report = Report {
            config: "test".into(),
            machine,
            cases: vec![case(9, vec![cycle("cpu", 1.0), cycle("gpu", 5.0)]), case(1000, vec![cycle("cpu", 40.0)])],
            rigs: Vec::new(),
            targets: Vec::new(),
            stream: None,
            robot_body: Vec::new(),
            frame_targets: Vec::new(),
        };
        let series = series(&report, Sweep::Points);
        let find = |name: &str| series.iter().find(|s| s.name == name).map(|s| s.points.clone());
        assert_eq!(find("cpu warm"), Some(vec![(9.0, 1.0), (1000.0, 40.0)]));
        assert_eq!(find("gpu warm"), Some(vec![(9.0, 5.0)]));
        assert_eq!(find("gpu new frame"), Some(vec![(9.0, 10.0)]));
    }
}
