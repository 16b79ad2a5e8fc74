//! Vulkan-only device set-up and the plumbing that turns wgpu errors into [`RenderError`]s.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::{RenderError, Result};

/// The adapter a dataset was rendered on, recorded in `dataset.json` (outputs are bit-identical
/// only on the same driver).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub driver: String,
    pub driver_info: String,
    pub backend: String,
    pub device_type: String,
}

/// Generous: lavapipe renders a frame in tens of milliseconds; a hung driver should not hang us.
const POLL_TIMEOUT: Duration = Duration::from_secs(120);

/// A device plus the errors its uncaptured-error and device-lost callbacks reported.
pub(crate) struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterSummary,
    /// The first error no error scope caught (wgpu's default handler would panic instead).
    uncaptured: Arc<Mutex<Option<String>>>,
}

impl Gpu {
    /// Opens the first Vulkan adapter. Vulkan is forced: wgpu's GL fallback on llvmpipe cannot
    /// render to the float targets the label pass needs, and would fail far from the cause.
    pub fn open() -> Result<Self> {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        descriptor.backends = wgpu::Backends::VULKAN;
        let instance = wgpu::Instance::new(descriptor);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoVulkanAdapter {
            reason: e.to_string(),
        })?;
        let info = adapter.get_info();
        if info.backend != wgpu::Backend::Vulkan {
            return Err(RenderError::NoVulkanAdapter {
                reason: format!("the only adapter, {}, uses {:?}", info.name, info.backend),
            });
        }
        let summary = AdapterSummary {
            name: info.name.clone(),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("pdhuman-render"),
            // Every format and sample count used is guaranteed by WebGPU: no optional features.
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::default(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| RenderError::Device {
            adapter: summary.name.clone(),
            message: e.to_string(),
        })?;

        let uncaptured = Arc::new(Mutex::new(None));
        let sink = Arc::clone(&uncaptured);
        device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
            record(&sink, error.to_string())
        }));
        let sink = Arc::clone(&uncaptured);
        device.set_device_lost_callback(move |reason, message| {
            record(&sink, format!("device lost ({reason:?}): {message}"))
        });
        Ok(Gpu {
            device,
            queue,
            adapter: summary,
            uncaptured,
        })
    }

    /// Runs `work` inside validation and out-of-memory error scopes and reports what they caught,
    /// or an error that escaped to the uncaptured handler in the meantime.
    pub fn scoped<T>(&self, stage: &'static str, work: impl FnOnce() -> Result<T>) -> Result<T> {
        let out_of_memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let result = work();
        let validation = pollster::block_on(validation.pop());
        let out_of_memory = pollster::block_on(out_of_memory.pop());
        if let Some(error) = validation.or(out_of_memory) {
            return Err(RenderError::Gpu {
                stage,
                message: error.to_string(),
            });
        }
        self.check_uncaptured(stage)?;
        result
    }

    /// Waits until `submission` has finished on the GPU, at most [`POLL_TIMEOUT`].
    pub fn wait(&self, submission: wgpu::SubmissionIndex, stage: &'static str) -> Result<()> {
        let poll = self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(submission),
            timeout: Some(POLL_TIMEOUT),
        });
        match poll {
            Ok(_) => self.check_uncaptured(stage),
            Err(wgpu::PollError::Timeout) => Err(RenderError::Timeout {
                stage,
                seconds: POLL_TIMEOUT.as_secs(),
            }),
            Err(e) => Err(RenderError::Gpu {
                stage,
                message: e.to_string(),
            }),
        }
    }

    pub fn check_uncaptured(&self, stage: &'static str) -> Result<()> {
        let taken = self
            .uncaptured
            .lock()
            .map(|mut e| e.take())
            .unwrap_or_else(|p| p.into_inner().take());
        match taken {
            Some(message) => Err(RenderError::Gpu { stage, message }),
            None => Ok(()),
        }
    }
}

fn record(sink: &Mutex<Option<String>>, message: String) {
    let mut slot = sink.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    slot.get_or_insert(message);
}
