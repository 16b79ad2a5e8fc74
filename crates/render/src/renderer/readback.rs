//! Pipelined readback: every readable target is copied into padded (256-byte rows) staging
//! buffers in the frame's own submission. [`FRAMES_IN_FLIGHT`] staging sets let a caller keep
//! that many frames queued; they finish in submission order.

use std::collections::VecDeque;
use std::sync::mpsc;

use super::FRAMES_IN_FLIGHT;
use crate::device::Gpu;
use crate::{RenderError, RenderedImages, Result};

/// A render target that is read back, with its padded row pitch.
pub(super) struct Readable {
    pub texture: wgpu::Texture,
    /// Created once: the passes attach the same views every frame.
    pub view: wgpu::TextureView,
    bytes_per_pixel: u32,
    padded_bytes_per_row: u32,
}

impl Readable {
    /// `extra_usage` on top of rendering into it and copying it out (a later pass may read it).
    pub fn new(
        device: &wgpu::Device,
        label: &str,
        format: wgpu::TextureFormat,
        size: (u32, u32),
        extra_usage: wgpu::TextureUsages,
    ) -> Self {
        let (width, height) = size;
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | extra_usage,
            view_formats: &[],
        });
        let bytes_per_pixel = format.block_copy_size(None).unwrap_or(4);
        Readable {
            view: texture.create_view(&Default::default()),
            texture,
            bytes_per_pixel,
            padded_bytes_per_row: (width * bytes_per_pixel)
                .next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT),
        }
    }

    /// This target's pixels without the rows' padding, from a mapped staging buffer, as `T`s
    /// (a pixel is `bytes_per_pixel` bytes of them): each row copied once, straight into the
    /// typed buffer.
    fn unpadded<T: bytemuck::Pod>(&self, mapped: &[u8]) -> Vec<T> {
        let size = self.texture.size();
        let row = (size.width * self.bytes_per_pixel) as usize;
        let mut plane = vec![T::zeroed(); row * size.height as usize / size_of::<T>()];
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(&mut plane);
        for (y, out) in bytes.chunks_exact_mut(row).enumerate() {
            let start = y * self.padded_bytes_per_row as usize;
            out.copy_from_slice(&mapped[start..start + row]);
        }
        plane
    }
}

/// The readable targets: RGB (resolved), part, UV, z and the person mask, in the order of
/// [`RenderedImages`].
pub(super) type Readables = [Readable; 5];

/// One set of staging buffers, in the order of [`Readables`].
struct StagingSet {
    buffers: Vec<wgpu::Buffer>,
}

/// A submitted frame whose staging set is being mapped.
pub(super) struct InFlight {
    slot: usize,
    /// `None` for the frame of a one-off [`super::Renderer::render`].
    tag: Option<u64>,
    submission: wgpu::SubmissionIndex,
    mapped: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

/// The staging sets, the frames in flight, and the finished frames not yet collected.
pub(super) struct Readback {
    staging: Vec<StagingSet>,
    in_flight: VecDeque<InFlight>,
    ready: VecDeque<(u64, RenderedImages)>,
}

impl Readback {
    pub fn new(device: &wgpu::Device, readables: &Readables) -> Self {
        let staging = (0..FRAMES_IN_FLIGHT)
            .map(|_| StagingSet {
                buffers: readables
                    .iter()
                    .map(|r| {
                        device.create_buffer(&wgpu::BufferDescriptor {
                            label: Some("staging"),
                            size: (r.padded_bytes_per_row * r.texture.height()) as u64,
                            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                            mapped_at_creation: false,
                        })
                    })
                    .collect(),
            })
            .collect();
        Readback {
            staging,
            in_flight: VecDeque::new(),
            ready: VecDeque::new(),
        }
    }

    /// Whether all [`FRAMES_IN_FLIGHT`] staging sets are in use.
    pub fn is_full(&self) -> bool {
        self.in_flight.len() >= FRAMES_IN_FLIGHT
    }

    pub fn has_in_flight(&self) -> bool {
        !self.in_flight.is_empty()
    }

    /// A staging set no frame in flight uses, `None` when [`Readback::is_full`].
    pub fn free_slot(&self) -> Option<usize> {
        (0..FRAMES_IN_FLIGHT).find(|s| self.in_flight.iter().all(|f| f.slot != *s))
    }

    /// Records the copies of every readable target into staging set `slot`.
    pub fn record_copies(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        readables: &Readables,
        slot: usize,
    ) {
        for (readable, buffer) in readables.iter().zip(&self.staging[slot].buffers) {
            encoder.copy_texture_to_buffer(
                readable.texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(readable.padded_bytes_per_row),
                        rows_per_image: Some(readable.texture.height()),
                    },
                },
                readable.texture.size(),
            );
        }
    }

    /// Asks for staging set `slot` to be mapped once `submission` (which copied into it) is
    /// done; [`Readback::track`] then queues the frame. Two steps so the request can be made
    /// inside the submission's error scope.
    pub fn request_mapping(
        &self,
        slot: usize,
        tag: Option<u64>,
        submission: wgpu::SubmissionIndex,
    ) -> InFlight {
        let (sender, mapped) = mpsc::channel();
        for buffer in &self.staging[slot].buffers {
            let sender = sender.clone();
            buffer.map_async(wgpu::MapMode::Read, .., move |result| {
                // The receiver lives until the frame is finished; a send can only fail if
                // the renderer was dropped, when nobody needs the result.
                let _ = sender.send(result);
            });
        }
        InFlight {
            slot,
            tag,
            submission,
            mapped,
        }
    }

    /// Queues `frame` as the newest in flight.
    pub fn track(&mut self, frame: InFlight) {
        self.in_flight.push_back(frame);
    }

    /// Keeps a finished frame for [`Readback::take_ready`].
    pub fn keep(&mut self, tag: u64, images: RenderedImages) {
        self.ready.push_back((tag, images));
    }

    /// The oldest kept frame.
    pub fn take_ready(&mut self) -> Option<(u64, RenderedImages)> {
        self.ready.pop_front()
    }

    /// Waits for the oldest frame in flight and returns its tag and images.
    pub fn finish_oldest(
        &mut self,
        gpu: &Gpu,
        readables: &Readables,
    ) -> Result<(Option<u64>, RenderedImages)> {
        let Some(frame) = self.in_flight.pop_front() else {
            return Err(RenderError::Gpu {
                stage: "readback",
                message: "no frame is in flight".into(),
            });
        };
        gpu.wait(frame.submission, "readback")?;
        let buffers = &self.staging[frame.slot].buffers;
        for _ in buffers {
            match frame.mapped.try_recv() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => {
                    return Err(RenderError::Gpu {
                        stage: "readback",
                        message: e.to_string(),
                    });
                }
                Err(_) => {
                    return Err(RenderError::Gpu {
                        stage: "readback",
                        message: "a staging buffer was not mapped after its submission finished"
                            .into(),
                    });
                }
            }
        }
        let views = buffers
            .iter()
            .map(|buffer| {
                buffer.get_mapped_range(..).map_err(|e| RenderError::Gpu {
                    stage: "readback",
                    message: e.to_string(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let [rgba, part, uv, depth, mask] = readables;
        let size = rgba.texture.size();
        let images = RenderedImages {
            width: size.width,
            height: size.height,
            rgb: drop_alpha(&rgba.unpadded::<u8>(&views[0])),
            part: part.unpadded(&views[1]),
            uv: uv.unpadded(&views[2]),
            depth: depth.unpadded(&views[3]),
            // Written as 1.0 (255) or cleared to 0: already the file's values.
            mask: mask.unpadded(&views[4]),
        };
        drop(views);
        for buffer in buffers {
            buffer.unmap();
        }
        Ok((frame.tag, images))
    }
}

/// RGB of RGBA8 pixels.
fn drop_alpha(rgba: &[u8]) -> Vec<u8> {
    let mut rgb = vec![0; rgba.len() / 4 * 3];
    for (out, pixel) in rgb.chunks_exact_mut(3).zip(rgba.chunks_exact(4)) {
        out.copy_from_slice(&pixel[..3]);
    }
    rgb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropping_alpha_keeps_each_pixels_rgb_in_order() {
        assert_eq!(drop_alpha(&[1, 2, 3, 4, 5, 6, 7, 8]), [1, 2, 3, 5, 6, 7]);
        assert_eq!(drop_alpha(&[]), [] as [u8; 0]);
    }
}
