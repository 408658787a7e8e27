//! The principal's `occupied_from` of the uploaded frame, kept on the host with its block
//! minima: what [`super::Plan::prepare_points`] reads to leave out the window tiles that are
//! free beyond every depth where their rays come within ρ (the CPU scan's first tile test).
//! The GPU path reads it back from `evidence_depth` once per frame; the twin copies its own.

use crate::camera::Intrinsics;
use crate::query::min_pyramid::{Beyond, MinPyramid, Rect};
use std::convert::Infallible;

/// One principal image of `occupied_from` (metres, row-major) and its [`MinPyramid`].
#[derive(Clone, Debug)]
pub struct PrincipalOccupied {
    from: Vec<f32>,
    minima: MinPyramid,
}

impl PrincipalOccupied {
    /// For `principal`'s images; before any frame every pixel reads 0 m, so that no tile is free.
    pub fn new(principal: &Intrinsics) -> Self {
        let (width, height) = (principal.width as usize, principal.height as usize);
        let from = vec![0.0; width * height];
        let minima = MinPyramid::new(&from, width, height);
        PrincipalOccupied { from, minima }
    }

    /// A new frame: `write` fills the whole image (row-major), then the minima are made again.
    pub fn update<E>(&mut self, write: impl FnOnce(&mut [f32]) -> Result<(), E>) -> Result<(), E> {
        write(&mut self.from)?;
        self.minima.rebuild(&self.from);
        Ok(())
    }

    /// A new frame's values (the whole image, row-major).
    pub fn set(&mut self, values: &[f32]) {
        let copy = |from: &mut [f32]| {
            from.copy_from_slice(values);
            Ok::<(), Infallible>(())
        };
        let Ok(()) = self.update(copy);
    }

    /// Whether every pixel of `rect` is free to `depth` (metres) or beyond; a NaN never is.
    pub fn free_beyond(&self, rect: Rect, depth: f64) -> bool {
        self.minima.all_beyond(&self.from, rect, Beyond { depth, strict: false })
    }
}
