//! CPU twin of `shaders/query_reduce.wgsl`.

use crate::gpu::layout::{Accum, INF_BITS, NO_HIT, PointJob, QueryParams};

/// Twin of the `query_reduce` entry point.
#[expect(clippy::needless_range_loop, reason = "the shader's indexing, kept to read side by side")]
pub fn query_reduce(params: &QueryParams, points: &[PointJob], partials: &[Accum], accums: &mut [Accum]) {
    for n in 0..params.point_count as usize {
        let point = points[n];
        let mut best_bits = INF_BITS;
        let mut key = NO_HIT;
        let mut nearest = [0.0f32; 3];
        let mut sum = [0.0f32; 3];
        let mut count = 0u32;
        for j in 0..point.jobs {
            let part = partials[(point.job_offset + j) as usize];
            count += part.count;
            for c in 0..3 {
                sum[c] += part.sum[c];
            }
            let bits = part.best.to_bits();
            if part.count > 0 && (bits < best_bits || (bits == best_bits && part.key < key)) {
                best_bits = bits;
                key = part.key;
                nearest = part.nearest;
            }
        }
        accums[n] = Accum { nearest, best: f32::from_bits(best_bits), sum, count, key, pad0: 0, pad1: 0, pad2: 0 };
    }
}
