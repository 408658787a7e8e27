//! Minima of a secondary camera's `free_until` over `2^L × 2^L` pixel blocks, made once per
//! frame: whether every pixel of a footprint sees beyond a depth is decided from a few block
//! minima, descending only into the blocks that hold a nearer value. The answer is exact (the
//! same as testing every pixel); only its cost depends on the blocks.

/// Inclusive pixel rectangle `x0..=x1`, `y0..=y1` of one image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

/// A test on every pixel's value (metres): `value > depth` (strict) or `value >= depth`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beyond {
    pub depth: f64,
    pub strict: bool,
}

impl Beyond {
    #[inline]
    fn holds(&self, v: f32) -> bool {
        let v = v as f64;
        if self.strict { v > self.depth } else { v >= self.depth }
    }
}

/// Block minima of one image, level `L >= 1` holding `ceil(w / 2^L) × ceil(h / 2^L)` blocks;
/// level 0 is the image itself, passed to each query.
#[derive(Clone, Debug)]
pub struct MinPyramid {
    width: usize,
    height: usize,
    /// `levels[L - 1]`: (blocks per row, minima row-major).
    levels: Vec<(usize, Vec<f32>)>,
}

impl MinPyramid {
    /// The pyramid of `base` (`width × height`, row-major). A NaN counts as the nearest value.
    pub fn new(base: &[f32], width: usize, height: usize) -> Self {
        let mut pyramid = MinPyramid { width, height, levels: Vec::new() };
        pyramid.rebuild(base);
        pyramid
    }

    /// Makes this the pyramid of `base`, an image of the same size, in the levels' allocations.
    pub fn rebuild(&mut self, base: &[f32]) {
        let (width, height) = (self.width, self.height);
        assert_eq!(base.len(), width * height, "the pyramid's base is a whole image");
        let mut spare = std::mem::take(&mut self.levels).into_iter();
        let mut levels: Vec<(usize, Vec<f32>)> = Vec::new();
        let (mut w, mut h) = (width, height);
        while w > 1 || h > 1 {
            let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
            let below: &[f32] = levels.last().map_or(base, |l| &l.1);
            // Only the image itself may hold NaN; a NaN counts as the nearest value.
            let nan_low = levels.is_empty();
            let min4 = |a: f32, b: f32, c: f32, d: f32| {
                let m = a.min(b).min(c.min(d));
                if nan_low && (a + b + c + d).is_nan() { f32::NEG_INFINITY } else { m }
            };
            let mut min = spare.next().map(|(_, v)| v).unwrap_or_default();
            min.clear();
            min.reserve(nw * nh);
            for by in 0..nh {
                let r0 = &below[2 * by * w..][..w];
                let r1 = if 2 * by + 1 < h { &below[(2 * by + 1) * w..][..w] } else { r0 };
                let pairs = r0.chunks_exact(2).zip(r1.chunks_exact(2));
                min.extend(pairs.map(|(a, b)| min4(a[0], a[1], b[0], b[1])));
                if w % 2 == 1 {
                    let (a, b) = (r0[w - 1], r1[w - 1]);
                    min.push(min4(a, a, b, b));
                }
            }
            levels.push((nw, min));
            (w, h) = (nw, nh);
        }
        self.levels = levels;
    }

    #[inline]
    fn value(&self, base: &[f32], level: usize, bx: usize, by: usize) -> f32 {
        if level == 0 {
            base[by * self.width + bx]
        } else {
            let (w, min) = &self.levels[level - 1];
            min[by * w + bx]
        }
    }

    /// Whether every pixel of `rect` (inside the image) of `base` passes `test`; `base` must be
    /// the image the pyramid was made from.
    pub fn all_beyond(&self, base: &[f32], rect: Rect, test: Beyond) -> bool {
        debug_assert!(base.len() == self.width * self.height);
        debug_assert!(rect.x0 <= rect.x1 && rect.y0 <= rect.y1);
        debug_assert!((rect.x1 as usize) < self.width && (rect.y1 as usize) < self.height);
        let span = (rect.x1 - rect.x0).max(rect.y1 - rect.y0) + 1;
        // Blocks a quarter of the rectangle's span: a few of them cover it, and little of them
        // lies outside it (a nearer value there costs a descent).
        let level = (u32::BITS - (span - 1).leading_zeros()).saturating_sub(2).min(self.levels.len() as u32) as usize;
        self.blocks_pass(
            base,
            level,
            rect,
            (rect.x0 as usize >> level, rect.x1 as usize >> level),
            (rect.y0 as usize >> level, rect.y1 as usize >> level),
            test,
        )
    }

    /// Whether every pixel of `rect` in blocks `bx0..=bx1` × `by0..=by1` of `level` passes.
    fn blocks_pass(
        &self,
        base: &[f32],
        level: usize,
        rect: Rect,
        (bx0, bx1): (usize, usize),
        (by0, by1): (usize, usize),
        test: Beyond,
    ) -> bool {
        let inside = |b: usize, lo: u32, hi: u32| (lo as usize) <= b << level && ((b + 1) << level) - 1 <= hi as usize;
        for by in by0..=by1 {
            let inside_y = inside(by, rect.y0, rect.y1);
            for bx in bx0..=bx1 {
                if test.holds(self.value(base, level, bx, by)) {
                    continue;
                }
                // A block inside the rectangle holds the nearer value there.
                if level == 0 || (inside_y && inside(bx, rect.x0, rect.x1)) {
                    return false;
                }
                // Some pixel of the block is nearer: look at the children that meet the rectangle.
                let l = level - 1;
                let cx = ((2 * bx).max(rect.x0 as usize >> l), (2 * bx + 1).min(rect.x1 as usize >> l));
                let cy = ((2 * by).max(rect.y0 as usize >> l), (2 * by + 1).min(rect.y1 as usize >> l));
                if !self.blocks_pass(base, l, rect, cx, cy, test) {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(all(test, feature = "scene"))]
mod tests {
    use super::*;
    use crate::scene::rng::SplitMix64;

    #[test]
    fn every_rectangle_and_threshold_agrees_with_the_pixel_scan() {
        let mut rng = SplitMix64::new(0x7079);
        for case in 0..40 {
            let (w, h) = (1 + rng.below(70), 1 + rng.below(50));
            let base: Vec<f32> = (0..w * h)
                .map(|_| match rng.below(20) {
                    0 => 0.0,
                    1 => f32::NAN,
                    2 => f32::INFINITY,
                    _ => rng.range(0.5, 4.0) as f32,
                })
                .collect();
            let pyramid = MinPyramid::new(&base, w, h);
            for _ in 0..300 {
                let (xa, xb) = (rng.below(w) as u32, rng.below(w) as u32);
                let (ya, yb) = (rng.below(h) as u32, rng.below(h) as u32);
                let rect = Rect { x0: xa.min(xb), x1: xa.max(xb), y0: ya.min(yb), y1: ya.max(yb) };
                // Thresholds at pixel values too, where strict and not strict differ.
                let pick = base[rng.below(base.len())] as f64;
                let depth = if rng.below(2) == 0 { pick } else { rng.range(0.0, 4.5) };
                for strict in [true, false] {
                    let test = Beyond { depth, strict };
                    let scan = (rect.y0..=rect.y1).all(|y| {
                        (rect.x0..=rect.x1).all(|x| {
                            let v = base[y as usize * w + x as usize] as f64;
                            if strict { v > depth } else { v >= depth }
                        })
                    });
                    assert_eq!(pyramid.all_beyond(&base, rect, test), scan, "case {case} {w}x{h} {rect:?} {test:?}");
                }
            }
        }
    }
}
