//! Prints the GPU adapter the GPU tests run on (lavapipe preferred), or why there is none.

use depthgrid::gpu::{AdapterPreference, GpuContext};

fn main() -> std::process::ExitCode {
    match GpuContext::headless(AdapterPreference::PreferSoftware) {
        Ok(context) => {
            println!("GPU adapter: {}", context.describe());
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("GPU adapter: none: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
