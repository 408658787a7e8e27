#![no_main]

use depthgrid::frame::DepthFormat;

#[path = "../entry_points.rs"]
mod entry_points;

// Every input through both decoders: the formats' magic bytes are for the decoders to judge.
libfuzzer_sys::fuzz_target!(
    init: {
        // The EXR decoder's own panics on corrupt files are caught by `decode_depth` and become
        // its error (src/frame/image.rs); every other panic still aborts for libFuzzer.
        let abort = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !info.location().is_some_and(|l| l.file().contains("/exr-")) {
                abort(info);
            }
        }));
    },
    |data: &[u8]| {
        let _ = entry_points::depth_image(data, DepthFormat::Png16);
        let _ = entry_points::depth_image(data, DepthFormat::ExrF32);
    }
);
