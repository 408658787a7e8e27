//! A headless device for hosts that bring none, and the two wgpu idioms the GPU path uses
//! everywhere: an error scope around each step and a readback with a timeout.

use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::error::GpuError;

/// Which adapters [`GpuContext::headless`] takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterPreference {
    /// A hardware GPU when there is one, else a software one (lavapipe).
    PreferHardware,
    /// A software adapter (`DeviceType::Cpu`) when there is one: reproducible test runs.
    PreferSoftware,
    /// Hardware GPUs only.
    HardwareOnly,
}

/// An instance, adapter, device and queue of our own.
#[derive(Debug)]
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    lost: Arc<Mutex<Option<String>>>,
}

/// `Vulkan, Metal, Dx12`: the native backends searched, in words.
fn backend_names(backends: wgpu::Backends) -> String {
    let named = [
        (wgpu::Backends::VULKAN, "Vulkan"),
        (wgpu::Backends::METAL, "Metal"),
        (wgpu::Backends::DX12, "Dx12"),
        (wgpu::Backends::GL, "GL"),
    ];
    let names: Vec<&str> = named.iter().filter(|(b, _)| backends.contains(*b)).map(|(_, n)| *n).collect();
    if names.is_empty() { "no native backend".into() } else { names.join(", ") }
}

fn is_software(info: &wgpu::AdapterInfo) -> bool {
    info.device_type == wgpu::DeviceType::Cpu
}

impl GpuContext {
    /// Opens a device on the adapter `preference` picks among those of the backends `WGPU_BACKEND`
    /// names (Vulkan, Metal and DX12 by default), with the adapter's own limits.
    pub fn headless(preference: AdapterPreference) -> Result<Self, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        // Compute needs no GL, whose probe prints errors on a headless machine.
        if std::env::var_os("WGPU_BACKEND").is_none() {
            desc.backends = wgpu::Backends::PRIMARY;
        }
        let backends = desc.backends;
        let instance = wgpu::Instance::new(desc);
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let rank = |a: &wgpu::Adapter| {
            let info = a.get_info();
            let software = is_software(&info);
            match preference {
                AdapterPreference::PreferSoftware => u8::from(!software),
                _ => match info.device_type {
                    wgpu::DeviceType::DiscreteGpu => 0,
                    wgpu::DeviceType::IntegratedGpu => 1,
                    wgpu::DeviceType::VirtualGpu | wgpu::DeviceType::Other => 2,
                    wgpu::DeviceType::Cpu => 3,
                },
            }
        };
        let skipped: Vec<String> = adapters
            .iter()
            .map(|a| a.get_info())
            .filter(|info| preference == AdapterPreference::HardwareOnly && is_software(info))
            .map(|info| describe_adapter(&info))
            .collect();
        let adapter = adapters
            .into_iter()
            .filter(|a| preference != AdapterPreference::HardwareOnly || !is_software(&a.get_info()))
            .min_by_key(rank)
            .ok_or_else(|| GpuError::NoAdapter { backends: backend_names(backends), skipped })?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("depthgrid"),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::RequestDevice { adapter: info.name.clone(), message: e.to_string() })?;
        let lost = Arc::new(Mutex::new(None));
        let sink = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut slot) = sink.lock() {
                *slot = Some(format!("{reason:?}: {message}"));
            }
        });
        Ok(GpuContext { instance, adapter, device, queue, info, lost })
    }

    /// Why the device was lost, if it was.
    pub fn lost_reason(&self) -> Option<String> {
        self.lost.lock().ok().and_then(|s| s.clone())
    }

    /// A shared handle to the device-lost reason, for [`super::GpuQuery::watch_device_lost`].
    pub fn lost_flag(&self) -> Arc<Mutex<Option<String>>> {
        self.lost.clone()
    }

    /// One line naming the adapter: name, type, backend, driver.
    pub fn describe(&self) -> String {
        describe_adapter(&self.info)
    }
}

pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {:?}, driver {} {})", info.name, info.device_type, info.backend, info.driver, info.driver_info)
}

/// Runs `f` inside validation, out-of-memory and internal error scopes; the first error caught
/// becomes the result.
pub(crate) fn scoped<T>(device: &wgpu::Device, during: &'static str, f: impl FnOnce() -> T) -> Result<T, GpuError> {
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
    let value = f();
    let errors =
        [pollster::block_on(internal.pop()), pollster::block_on(oom.pop()), pollster::block_on(validation.pop())];
    match errors.into_iter().flatten().next() {
        Some(e) => Err(GpuError::from_wgpu(during, e)),
        None => Ok(value),
    }
}

/// Waits for `submission` and copies the first `out.len()` elements of the mappable `staging`
/// buffer into `out`; `timeout` bounds the wait.
pub(crate) fn read_back<T: bytemuck::Pod>(
    device: &wgpu::Device,
    staging: &wgpu::Buffer,
    submission: wgpu::SubmissionIndex,
    out: &mut [T],
    timeout: Duration,
    during: &'static str,
) -> Result<(), GpuError> {
    let bytes = std::mem::size_of_val(out) as u64;
    if bytes == 0 {
        return Ok(());
    }
    let slice = staging.slice(..bytes);
    let (tx, rx) = mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::Wait { submission_index: Some(submission), timeout: Some(timeout) }).map_err(|e| {
        match e {
            wgpu::PollError::Timeout => GpuError::ReadbackTimeout { during, waited: timeout },
            other => GpuError::Readback { during, message: other.to_string() },
        }
    })?;
    match rx.recv_timeout(timeout) {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(GpuError::Readback { during, message: e.to_string() }),
        Err(_) => return Err(GpuError::ReadbackTimeout { during, waited: timeout }),
    }
    {
        let view = slice.get_mapped_range().map_err(|e| GpuError::Readback { during, message: e.to_string() })?;
        out.copy_from_slice(bytemuck::cast_slice(&view));
    }
    staging.unmap();
    Ok(())
}
