//! One frame: its inputs checked and turned into uniforms and posed corners, uploaded, and its
//! passes recorded.

use super::bindings::SURFACE;
use super::gpu_types::FrameUniforms;
use super::materials::garment_uniforms;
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
        self.mesh.pose(frame.vertices_cam, frame.normals_cam);
        self.garments
            .prepare(&self.gpu.device, frame.garments.as_ref());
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
            garments: garment_uniforms(frame.clothing),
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
        self.textures.write(queue, frame.clothing, frame.backplate);
        self.mesh.write(queue);
        self.garments.write(queue);
        queue.write_buffer(&self.bind_groups.uniforms, 0, bytemuck::bytes_of(uniforms));
    }

    /// Records the frame's two passes (labels then RGB with MSAA, surface then shading
    /// without), the background from the backplate or the environment, and, with a staging slot,
    /// the copies of every readable target.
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
        let [rgb, part, uv, z, mask] = &self.targets.readables;
        let color = |view, load, store| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load, store },
            })
        };
        let clear = |view| {
            color(
                view,
                wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                wgpu::StoreOp::Store,
            )
        };
        // Reversed-Z: 0 is infinitely far.
        let depth = |view, load, store| {
            Some(wgpu::RenderPassDepthStencilAttachment {
                view,
                depth_ops: Some(wgpu::Operations { load, store }),
                stencil_ops: None,
            })
        };
        let cleared_depth = |view| depth(view, wgpu::LoadOp::Clear(0.0), wgpu::StoreOp::Discard);
        let rgb_attachment = |view, resolve_target, store| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    // The body and the background cover every pixel, so nothing needs clearing
                    // to a value.
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store,
                },
            })
        };
        let draw_body = |pass: &mut wgpu::RenderPass, pipeline, dressed: bool| {
            pass.set_pipeline(pipeline);
            pass.set_vertex_buffer(0, mesh.corners.slice(..));
            pass.set_vertex_buffer(1, mesh.posed_corners.slice(..));
            if dressed {
                pass.set_vertex_buffer(2, mesh.garment_corners.slice(..));
            }
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.index_count, 0, 0..1);
        };
        // After the body, so the body's own depth test has settled the labels; the garment
        // pipelines leave the label targets as they are.
        let garments = &self.garments;
        let draw_garments = |pass: &mut wgpu::RenderPass, pipeline| {
            if garments.index_count > 0 {
                pass.set_pipeline(pipeline);
                pass.set_vertex_buffer(0, garments.vertices.slice(..));
                pass.set_index_buffer(garments.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..garments.index_count, 0, 0..1);
            }
        };
        let background = if backplate {
            &self.pipelines.backplate
        } else {
            &self.pipelines.environment
        };
        // In both layouts the body is drawn first and the background behind it: the depth test
        // keeps the background's shader off every pixel (or sample) the body covers.
        match &self.passes {
            PassLayout::Multisampled {
                label_pipeline,
                garment_mask_pipeline,
                label_depth,
                msaa,
            } => {
                let labels = [
                    clear(&part.view),
                    clear(&uv.view),
                    clear(&z.view),
                    clear(&mask.view),
                ];
                let mut labels =
                    self.begin_pass(&mut encoder, "labels", &labels, cleared_depth(label_depth));
                draw_body(&mut labels, label_pipeline, false);
                draw_garments(&mut labels, garment_mask_pipeline);
                drop(labels);
                // Only the resolved image is kept.
                let shaded = [rgb_attachment(
                    msaa,
                    Some(&rgb.view),
                    wgpu::StoreOp::Discard,
                )];
                let depth = cleared_depth(&self.targets.rgb_depth);
                let mut shaded = self.begin_pass(&mut encoder, "rgb", &shaded, depth);
                draw_body(&mut shaded, &self.pipelines.body, true);
                draw_garments(&mut shaded, &self.pipelines.garments);
                shaded.set_pipeline(background);
                shaded.draw(0..3, 0..1);
            }
            PassLayout::Deferred {
                shading_pipeline,
                surface_normal,
                surface_material,
                surface_group,
            } => {
                // The surface targets are read only where the body was drawn this frame, so
                // they keep the last frame's values elsewhere instead of being cleared.
                let kept = |view| color(view, wgpu::LoadOp::Load, wgpu::StoreOp::Store);
                let surface = [
                    clear(&part.view),
                    clear(&uv.view),
                    clear(&z.view),
                    kept(surface_normal),
                    kept(surface_material),
                ];
                let body_depth = &self.targets.rgb_depth;
                let depth_kept = depth(body_depth, wgpu::LoadOp::Clear(0.0), wgpu::StoreOp::Store);
                let mut surface = self.begin_pass(&mut encoder, "surface", &surface, depth_kept);
                draw_body(&mut surface, &self.pipelines.body, true);
                draw_garments(&mut surface, &self.pipelines.garments);
                drop(surface);
                let shaded = [
                    rgb_attachment(&rgb.view, None, wgpu::StoreOp::Store),
                    clear(&mask.view),
                ];
                let depth_read = depth(body_depth, wgpu::LoadOp::Load, wgpu::StoreOp::Discard);
                let mut shaded = self.begin_pass(&mut encoder, "shading", &shaded, depth_read);
                shaded.set_pipeline(shading_pipeline);
                shaded.set_bind_group(SURFACE.group, surface_group, &[]);
                shaded.draw(0..3, 0..1);
                shaded.set_pipeline(background);
                shaded.draw(0..3, 0..1);
            }
        }
        if let Some(slot) = readback_slot {
            self.readback
                .record_copies(&mut encoder, &self.targets.readables, slot);
        }
        encoder
    }

    /// A render pass with the scene and frame groups set.
    fn begin_pass<'e>(
        &self,
        encoder: &'e mut wgpu::CommandEncoder,
        label: &str,
        color_attachments: &[Option<wgpu::RenderPassColorAttachment>],
        depth_stencil_attachment: Option<wgpu::RenderPassDepthStencilAttachment>,
    ) -> wgpu::RenderPass<'e> {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(label),
            color_attachments,
            depth_stencil_attachment,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        self.bind_groups.set(&mut pass);
        pass
    }
}
