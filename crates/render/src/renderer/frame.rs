//! One frame: its inputs checked and turned into uniforms and posed corners, uploaded, and its
//! passes recorded.

use super::gpu_types::FrameUniforms;
use super::pipelines::PassLayout;
use super::validate::{validate_frame, validate_materials};
use super::{NEAR_PLANE_M, Renderer};
use crate::{FrameInput, Result};

impl Renderer {
    /// Validates the frame, computes its normals into the scratch buffer and its uniforms.
    pub(super) fn prepare_frame(&mut self, frame: &FrameInput) -> Result<FrameUniforms> {
        validate_frame(frame, self.mesh.vertex_count, self.irradiance_sh.len())?;
        let plate_size = self.textures.backplate_size((self.width, self.height));
        validate_materials(frame, self.mesh.dressable, plate_size)?;
        self.mesh.pose(frame.vertices_cam);
        let r = frame.camera_to_world;
        let rotation = frame.environment_rotation_deg.to_radians();
        Ok(FrameUniforms {
            intrinsics: [frame.fx, frame.fy, frame.cx, frame.cy],
            viewport: [
                self.width as f32,
                self.height as f32,
                NEAR_PLANE_M,
                frame.exposure,
            ],
            cam_to_world: [0, 1, 2].map(|i| [r[i][0], r[i][1], r[i][2], 0.0]),
            skin_tone: [
                frame.skin_tone[0],
                frame.skin_tone[1],
                frame.skin_tone[2],
                1.0,
            ],
            env: [
                rotation.cos(),
                rotation.sin(),
                self.coarsest_mip,
                frame.roughness,
            ],
            env_index: [frame.environment as u32, 0, 0, 0],
            garments: self.textures.prepare_garments(frame.clothing),
            light: [
                frame.light_tint[0],
                frame.light_tint[1],
                frame.light_tint[2],
                0.0,
            ],
            irradiance_sh: self.irradiance_sh[frame.environment],
        })
    }

    /// Queues the upload of the prepared vertices, uniforms, pattern tiles and the frame's
    /// backplate ahead of the next submission.
    pub(super) fn write_frame(&self, uniforms: &FrameUniforms, frame: &FrameInput) {
        let queue = &self.gpu.queue;
        self.textures.write(queue, frame.backplate);
        self.mesh.write(queue);
        queue.write_buffer(&self.bind_groups.uniforms, 0, bytemuck::bytes_of(uniforms));
    }

    /// Records both passes, the background from the backplate or the environment, and, with a
    /// staging slot, the copies of every readable target.
    pub(super) fn encode(
        &self,
        backplate: bool,
        readback_slot: Option<usize>,
    ) -> wgpu::CommandEncoder {
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        let mesh = &self.mesh;
        let [rgb, part, uv, z] = &self.targets.readables;
        let clear = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        let depth = |view| {
            Some(wgpu::RenderPassDepthStencilAttachment {
                view,
                // Reversed-Z: 0 is infinitely far.
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            })
        };
        let rgb_attachment = |view, resolve_target, store| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    // The background covers every pixel, so nothing needs clearing to a value.
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store,
                },
            })
        };
        let mut pass = match &self.passes {
            PassLayout::Multisampled {
                label_pipeline,
                label_depth,
                msaa,
            } => {
                {
                    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("labels"),
                        color_attachments: &[clear(&part.view), clear(&uv.view), clear(&z.view)],
                        depth_stencil_attachment: depth(label_depth),
                        timestamp_writes: None,
                        occlusion_query_set: None,
                        multiview_mask: None,
                    });
                    pass.set_pipeline(label_pipeline);
                    self.bind_groups.set(&mut pass);
                    pass.set_vertex_buffer(0, mesh.corners.slice(..));
                    pass.set_vertex_buffer(1, mesh.posed_corners.slice(..));
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh.index_count, 0, 0..1);
                }
                // Only the resolved image is kept.
                encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("rgb"),
                    color_attachments: &[rgb_attachment(
                        msaa,
                        Some(&rgb.view),
                        wgpu::StoreOp::Discard,
                    )],
                    depth_stencil_attachment: depth(&self.targets.rgb_depth),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
            }
            PassLayout::SinglePass => encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("rgb and labels"),
                color_attachments: &[
                    rgb_attachment(&rgb.view, None, wgpu::StoreOp::Store),
                    clear(&part.view),
                    clear(&uv.view),
                    clear(&z.view),
                ],
                depth_stencil_attachment: depth(&self.targets.rgb_depth),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            }),
        };
        self.bind_groups.set(&mut pass);
        // The body first, then the background behind it: the depth test keeps the background's
        // shader off every pixel (or sample) the body covers, the same image for less shading.
        pass.set_pipeline(&self.pipelines.body);
        pass.set_vertex_buffer(0, mesh.corners.slice(..));
        pass.set_vertex_buffer(1, mesh.posed_corners.slice(..));
        pass.set_vertex_buffer(2, mesh.garment_corners.slice(..));
        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.index_count, 0, 0..1);
        pass.set_pipeline(if backplate {
            &self.pipelines.backplate
        } else {
            &self.pipelines.environment
        });
        pass.draw(0..3, 0..1);
        drop(pass);
        if let Some(slot) = readback_slot {
            self.readback
                .record_copies(&mut encoder, &self.targets.readables, slot);
        }
        encoder
    }
}
