#![no_main]

use depthgrid::frame::DepthFormat;

#[path = "../entry_points.rs"]
mod entry_points;

// Every input through both decoders: the formats' magic bytes are for the decoders to judge.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = entry_points::depth_image(data, DepthFormat::Png16);
    let _ = entry_points::depth_image(data, DepthFormat::ExrF32);
});
