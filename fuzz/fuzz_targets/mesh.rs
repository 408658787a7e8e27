#![no_main]

#[path = "../entry_points.rs"]
mod entry_points;

// Every input as STL (binary or ASCII, which the reader tells apart) and as OBJ.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = entry_points::mesh(data, "stl");
    let _ = entry_points::mesh(data, "obj");
});
