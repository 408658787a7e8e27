//! The scaling curves as a PNG: one panel per sweep (median ms per frame on a log axis against
//! cameras, control points, rho, image size), one polyline per implementation, drawn by a small
//! rasterizer (lines, boxes, the 5x7 font of [`super::font`]).

use super::font::{GLYPH_WIDTH, glyph};
use super::report::{Report, Sweep};

type Rgb = [u8; 3];

const WHITE: Rgb = [255, 255, 255];
const BLACK: Rgb = [0, 0, 0];
const GRID: Rgb = [220, 220, 220];
const PALETTE: [Rgb; 8] = [
    [31, 119, 180],
    [23, 190, 207],
    [214, 39, 40],
    [255, 127, 14],
    [44, 160, 44],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
];

/// An RGB image, row-major.
pub struct Canvas {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
}

impl Canvas {
    pub fn new(width: usize, height: usize) -> Self {
        Canvas { width, height, pixels: WHITE.repeat(width * height) }
    }

    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = 3 * (y as usize * self.width + x as usize);
            self.pixels[i..i + 3].copy_from_slice(&c);
        }
    }

    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, c: Rgb) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.set(xx, yy, c);
            }
        }
    }

    /// A line `thickness` pixels wide (Bresenham, each step a square).
    pub fn line(&mut self, (x0, y0): (i64, i64), (x1, y1): (i64, i64), thickness: i64, c: Rgb) {
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
        let (mut x, mut y, mut err) = (x0, y0, dx + dy);
        let half = thickness / 2;
        loop {
            self.fill_rect(x - half, y - half, thickness, thickness, c);
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// `text` with its top-left corner at `(x, y)`, each font pixel `scale` pixels square.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: i64, c: Rgb) {
        for (n, ch) in text.chars().enumerate() {
            let Some(rows) = glyph(ch) else { continue };
            let x0 = x + n as i64 * (GLYPH_WIDTH as i64 + 1) * scale;
            for (row, bits) in rows.iter().enumerate() {
                for col in 0..GLYPH_WIDTH {
                    if bits >> (GLYPH_WIDTH - 1 - col) & 1 == 1 {
                        self.fill_rect(x0 + col as i64 * scale, y + row as i64 * scale, scale, scale, c);
                    }
                }
            }
        }
    }

    pub fn png(&self) -> Vec<u8> {
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, self.width as u32, self.height as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().expect("writing to memory");
        writer.write_image_data(&self.pixels).expect("writing to memory");
        writer.finish().expect("writing to memory");
        bytes
    }
}

/// Width in pixels of `text` at `scale`.
pub fn text_width(text: &str, scale: i64) -> i64 {
    text.chars().count() as i64 * (GLYPH_WIDTH as i64 + 1) * scale
}

/// A curve: its name and `(x label, x, ms)` points.
struct Series {
    name: String,
    points: Vec<(String, f64, f64)>,
}

fn series(report: &Report, sweep: Sweep) -> Vec<Series> {
    let cases: Vec<_> = report.cases.iter().filter(|c| c.sweep == sweep).collect();
    let x_of = |c: &super::report::CaseResult| match sweep {
        Sweep::Cameras => (c.cameras.to_string(), c.cameras as f64),
        Sweep::Points => (c.points.to_string(), (c.points as f64).log10()),
        Sweep::Rho => (format!("{:.1}", c.rho), c.rho),
        Sweep::Resolution => (format!("{}x{}", c.width, c.height), (c.width * c.height) as f64 / 1e6),
    };
    let Some(first) = cases.first() else { return Vec::new() };
    let mut out = Vec::new();
    for (k, t) in first.cycles.iter().enumerate() {
        for (what, warm) in [("warm", true), ("new frame", false)] {
            let points = cases
                .iter()
                .map(|c| {
                    let (label, x) = x_of(c);
                    let t = &c.cycles[k];
                    (label, x, if warm { t.warm.median_ms } else { t.new_frame.median_ms })
                })
                .collect();
            out.push(Series { name: format!("{} {what}", t.backend), points });
        }
    }
    for name in report.baseline_names() {
        let points = cases
            .iter()
            .map(|c| {
                let (label, x) = x_of(c);
                (label, x, c.baseline(&name).map_or(f64::NAN, |b| c.baselines[b].total_ms))
            })
            .collect();
        out.push(Series { name, points });
    }
    out
}

fn decade_label(k: i32) -> String {
    if k >= 0 { format!("{}", 10u64.pow(k as u32)) } else { format!("{:.*}", (-k) as usize, 10f64.powi(k)) }
}

fn panel(canvas: &mut Canvas, (x0, y0, w, h): (i64, i64, i64, i64), title: &str, series: &[Series]) {
    canvas.text(x0, y0, title, 2, BLACK);
    let (left, right, top, bottom) = (x0 + 70, x0 + w - 20, y0 + 26, y0 + h - 30);
    let values: Vec<f64> =
        series.iter().flat_map(|s| s.points.iter().map(|p| p.2)).filter(|v| *v > 0.0 && v.is_finite()).collect();
    let xs: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).collect();
    if values.is_empty() || xs.is_empty() {
        canvas.text(left, top + 20, "NOT MEASURED", 2, BLACK);
        return;
    }
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min).log10().floor() as i32;
    let mut hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max).log10().ceil() as i32;
    if hi <= lo {
        hi = lo + 1;
    }
    let (mut x_min, mut x_max) =
        (xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    if x_max - x_min < 1e-12 {
        x_min -= 1.0;
        x_max += 1.0;
    }
    let px = |x: f64| left + 10 + ((x - x_min) / (x_max - x_min) * (right - left - 20) as f64).round() as i64;
    let py = |ms: f64| bottom - ((ms.log10() - lo as f64) / (hi - lo) as f64 * (bottom - top) as f64).round() as i64;
    for k in lo..=hi {
        let y = py(10f64.powi(k));
        canvas.line((left, y), (right, y), 1, GRID);
        let label = decade_label(k);
        canvas.text(left - 6 - text_width(&label, 1), y - 3, &label, 1, BLACK);
    }
    canvas.line((left, top), (left, bottom), 1, BLACK);
    canvas.line((left, bottom), (right, bottom), 1, BLACK);
    if let Some(s) = series.first() {
        for (label, x, _) in &s.points {
            let x = px(*x);
            canvas.line((x, bottom), (x, bottom + 4), 1, BLACK);
            let width = text_width(label, 1);
            canvas.text((x - width / 2).clamp(x0, x0 + w - width), bottom + 8, label, 1, BLACK);
        }
    }
    canvas.text(x0, top - 2 + (bottom - top) / 2, "MS", 1, BLACK);
    for (n, s) in series.iter().enumerate() {
        let c = PALETTE[n % PALETTE.len()];
        let pts: Vec<(i64, i64)> =
            s.points.iter().filter(|p| p.2 > 0.0 && p.2.is_finite()).map(|p| (px(p.1), py(p.2))).collect();
        for w in pts.windows(2) {
            canvas.line(w[0], w[1], 2, c);
        }
        for &(x, y) in &pts {
            canvas.fill_rect(x - 3, y - 3, 7, 7, c);
        }
    }
}

/// The four sweeps' panels and a legend, as PNG bytes.
pub fn scaling_png(report: &Report) -> Vec<u8> {
    let (width, height) = (1200usize, 860usize);
    let mut canvas = Canvas::new(width, height);
    canvas.text(20, 12, &format!("DEPTHGRID BENCH ({}): MEDIAN MS PER FRAME, LOG SCALE", report.config), 2, BLACK);
    let titles = [
        (Sweep::Cameras, "CAMERAS"),
        (Sweep::Points, "CONTROL POINTS (LOG)"),
        (Sweep::Rho, "RHO (M)"),
        (Sweep::Resolution, "IMAGE SIZE (PIXELS)"),
    ];
    let mut names = Vec::new();
    for (n, (sweep, title)) in titles.into_iter().enumerate() {
        let s = series(report, sweep);
        if names.is_empty() {
            names = s.iter().map(|s| s.name.clone()).collect();
        }
        let (col, row) = ((n % 2) as i64, (n / 2) as i64);
        panel(&mut canvas, (20 + col * 590, 50 + row * 370, 570, 350), title, &s);
    }
    let (mut x, mut y) = (20i64, 50 + 2 * 370 + 12);
    for (n, name) in names.iter().enumerate() {
        let c = PALETTE[n % PALETTE.len()];
        let w = 30 + text_width(name, 2) + 30;
        if x + w > width as i64 {
            (x, y) = (20, y + 24);
        }
        canvas.line((x, y + 7), (x + 22, y + 7), 3, c);
        canvas.fill_rect(x + 8, y + 4, 7, 7, c);
        canvas.text(x + 30, y, name, 2, BLACK);
        x += w;
    }
    canvas.png()
}
