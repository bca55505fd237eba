//! Render passes, framebuffers, pipelines, samplers and descriptor sets.
//!
//! Each pass describes what it needs with small descriptions; these functions turn
//! them into named Vulkan objects. Every render pass has one subpass and conservative
//! external dependencies (all earlier writes visible on entry, all its writes visible on
//! exit): four passes a frame do not need finer barriers to be fast.

use std::ffi::CStr;

use ash::vk;

use super::guard::Guard;
use super::{Check, Context, Result};

const ENTRY: &CStr = c"main";

/// Every stage the renderer uses: bindings and push constants are visible to all.
pub(crate) const ALL_STAGES: vk::ShaderStageFlags = vk::ShaderStageFlags::from_raw(
    vk::ShaderStageFlags::VERTEX.as_raw()
        | vk::ShaderStageFlags::FRAGMENT.as_raw()
        | vk::ShaderStageFlags::COMPUTE.as_raw(),
);

#[derive(Clone, Copy, Debug)]
pub struct AttachmentDesc {
    pub format: vk::Format,
    /// `true` clears on load, `false` keeps what the image holds (it must then be in
    /// `initial`).
    pub clear: bool,
    pub store: bool,
    pub initial: vk::ImageLayout,
    pub layout: vk::ImageLayout,
    pub final_layout: vk::ImageLayout,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Blend {
    Opaque,
    /// `dst += src`: the caustic map's accumulation of beams.
    Additive,
    /// Colour left as it is: a draw that writes depth only.
    None,
}

/// Stride and `(location, format, offset)` of one interleaved vertex buffer.
pub type VertexInput = (u32, &'static [(u32, vk::Format, u32)]);

/// A graphics pipeline, with defaults for everything a pass does not say.
pub struct GraphicsPipelineDesc<'a> {
    pub name: &'a str,
    pub vertex: &'a [u32],
    pub fragment: &'a [u32],
    pub vertex_input: Option<VertexInput>,
    pub cull: vk::CullModeFlags,
    pub depth_test: bool,
    pub depth_write: bool,
    pub depth_compare: vk::CompareOp,
    /// Stencil test `== reference` with the reference set per draw, no writes.
    pub stencil_equal: bool,
    /// Stencil replaced by the fragment shader's exported value where depth passes.
    pub stencil_export: bool,
    pub colour_attachments: u32,
    /// Bit i: colour attachment i is written (the others keep what they hold).
    pub colour_writes: u32,
    pub blend: Blend,
    pub polygon_mode: vk::PolygonMode,
    pub topology: vk::PrimitiveTopology,
    pub render_pass: vk::RenderPass,
    pub layout: vk::PipelineLayout,
}

impl<'a> GraphicsPipelineDesc<'a> {
    pub fn new(
        name: &'a str,
        vertex: &'a [u32],
        fragment: &'a [u32],
        render_pass: vk::RenderPass,
        layout: vk::PipelineLayout,
    ) -> Self {
        Self {
            name,
            vertex,
            fragment,
            vertex_input: None,
            cull: vk::CullModeFlags::NONE,
            depth_test: false,
            depth_write: false,
            depth_compare: vk::CompareOp::LESS,
            stencil_equal: false,
            stencil_export: false,
            colour_attachments: 1,
            colour_writes: !0,
            blend: Blend::Opaque,
            polygon_mode: vk::PolygonMode::FILL,
            topology: vk::PrimitiveTopology::TRIANGLE_LIST,
            render_pass,
            layout,
        }
    }
}

impl Context {
    pub fn create_render_pass(
        &self,
        colour: &[AttachmentDesc],
        depth: Option<AttachmentDesc>,
        name: &str,
    ) -> Result<vk::RenderPass> {
        self.creation("vkCreateRenderPass")?;
        let describe = |a: &AttachmentDesc, is_depth: bool| {
            let load = if a.clear {
                vk::AttachmentLoadOp::CLEAR
            } else {
                vk::AttachmentLoadOp::LOAD
            };
            let store = if a.store {
                vk::AttachmentStoreOp::STORE
            } else {
                vk::AttachmentStoreOp::DONT_CARE
            };
            vk::AttachmentDescription::default()
                .format(a.format)
                .samples(vk::SampleCountFlags::TYPE_1)
                .load_op(load)
                .store_op(store)
                .stencil_load_op(if is_depth {
                    load
                } else {
                    vk::AttachmentLoadOp::DONT_CARE
                })
                .stencil_store_op(if is_depth {
                    store
                } else {
                    vk::AttachmentStoreOp::DONT_CARE
                })
                .initial_layout(a.initial)
                .final_layout(a.final_layout)
        };
        let mut attachments: Vec<_> = colour.iter().map(|a| describe(a, false)).collect();
        let colour_refs: Vec<_> = colour
            .iter()
            .enumerate()
            .map(|(i, a)| vk::AttachmentReference {
                attachment: i as u32,
                layout: a.layout,
            })
            .collect();
        let depth_ref = depth.map(|d| {
            attachments.push(describe(&d, true));
            vk::AttachmentReference {
                attachment: colour.len() as u32,
                layout: d.layout,
            }
        });
        let mut subpass = vk::SubpassDescription::default()
            .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
            .color_attachments(&colour_refs);
        if let Some(d) = depth_ref.as_ref() {
            subpass = subpass.depth_stencil_attachment(d);
        }
        let all = vk::AccessFlags::MEMORY_READ | vk::AccessFlags::MEMORY_WRITE;
        let dependencies = [
            vk::SubpassDependency::default()
                .src_subpass(vk::SUBPASS_EXTERNAL)
                .dst_subpass(0)
                .src_stage_mask(vk::PipelineStageFlags::ALL_COMMANDS)
                .dst_stage_mask(vk::PipelineStageFlags::ALL_GRAPHICS)
                .src_access_mask(vk::AccessFlags::MEMORY_WRITE)
                .dst_access_mask(all),
            vk::SubpassDependency::default()
                .src_subpass(0)
                .dst_subpass(vk::SUBPASS_EXTERNAL)
                .src_stage_mask(vk::PipelineStageFlags::ALL_GRAPHICS)
                .dst_stage_mask(vk::PipelineStageFlags::ALL_COMMANDS)
                .src_access_mask(vk::AccessFlags::MEMORY_WRITE)
                .dst_access_mask(all),
        ];
        let subpasses = [subpass];
        let info = vk::RenderPassCreateInfo::default()
            .attachments(&attachments)
            .subpasses(&subpasses)
            .dependencies(&dependencies);
        // SAFETY: the create info and its arrays outlive the call.
        let rp =
            unsafe { self.device.create_render_pass(&info, None) }.check("vkCreateRenderPass")?;
        self.name(rp, name);
        Ok(rp)
    }

    pub fn create_framebuffer(
        &self,
        render_pass: vk::RenderPass,
        views: &[vk::ImageView],
        extent: vk::Extent2D,
        name: &str,
    ) -> Result<vk::Framebuffer> {
        self.creation("vkCreateFramebuffer")?;
        let info = vk::FramebufferCreateInfo::default()
            .render_pass(render_pass)
            .attachments(views)
            .width(extent.width)
            .height(extent.height)
            .layers(1);
        // SAFETY: views match the render pass's attachments.
        let fb =
            unsafe { self.device.create_framebuffer(&info, None) }.check("vkCreateFramebuffer")?;
        self.name(fb, name);
        Ok(fb)
    }

    fn create_shader_module(&self, code: &[u32], name: &str) -> Result<vk::ShaderModule> {
        let info = vk::ShaderModuleCreateInfo::default().code(code);
        // SAFETY: `code` is SPIR-V produced by shaderc at build time.
        let m = unsafe { self.device.create_shader_module(&info, None) }
            .check("vkCreateShaderModule")?;
        self.name(m, name);
        Ok(m)
    }

    /// Destroys a shader module when dropped: pipelines need theirs only while they
    /// are created, whether that succeeds or not.
    fn shader_module_guard(
        &self,
        module: vk::ShaderModule,
    ) -> Guard<vk::ShaderModule, impl FnOnce(vk::ShaderModule) + '_> {
        Guard::new(module, |m| {
            // SAFETY: no pipeline creation that reads the module is in progress.
            unsafe { self.device.destroy_shader_module(m, None) }
        })
    }

    pub fn create_graphics_pipeline(
        &self,
        desc: &GraphicsPipelineDesc<'_>,
    ) -> Result<vk::Pipeline> {
        self.creation("vkCreateGraphicsPipelines")?;
        let vs =
            self.create_shader_module(desc.vertex, &format!("{}: vertex shader", desc.name))?;
        let vs = self.shader_module_guard(vs);
        let fs =
            self.create_shader_module(desc.fragment, &format!("{}: fragment shader", desc.name))?;
        let fs = self.shader_module_guard(fs);
        let stages = [
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(*vs)
                .name(ENTRY),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(*fs)
                .name(ENTRY),
        ];
        let (bindings, attributes): (Vec<_>, Vec<_>) = match desc.vertex_input {
            Some((stride, attrs)) => (
                vec![vk::VertexInputBindingDescription {
                    binding: 0,
                    stride,
                    input_rate: vk::VertexInputRate::VERTEX,
                }],
                attrs
                    .iter()
                    .map(
                        |&(location, format, offset)| vk::VertexInputAttributeDescription {
                            location,
                            binding: 0,
                            format,
                            offset,
                        },
                    )
                    .collect(),
            ),
            None => (vec![], vec![]),
        };
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(&bindings)
            .vertex_attribute_descriptions(&attributes);
        let assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(desc.topology);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(desc.polygon_mode)
            .cull_mode(desc.cull)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let multisample = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let stencil_op = if desc.stencil_export {
            vk::StencilOpState {
                fail_op: vk::StencilOp::KEEP,
                pass_op: vk::StencilOp::REPLACE,
                depth_fail_op: vk::StencilOp::KEEP,
                compare_op: vk::CompareOp::ALWAYS,
                compare_mask: 0xff,
                write_mask: 0xff,
                reference: 0,
            }
        } else {
            vk::StencilOpState {
                fail_op: vk::StencilOp::KEEP,
                pass_op: vk::StencilOp::KEEP,
                depth_fail_op: vk::StencilOp::KEEP,
                compare_op: vk::CompareOp::EQUAL,
                compare_mask: 0xff,
                write_mask: 0,
                reference: 0,
            }
        };
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(desc.depth_test)
            .depth_write_enable(desc.depth_write)
            .depth_compare_op(desc.depth_compare)
            .stencil_test_enable(desc.stencil_equal || desc.stencil_export)
            .front(stencil_op)
            .back(stencil_op);
        let blend_attachment = match desc.blend {
            Blend::Opaque => vk::PipelineColorBlendAttachmentState::default()
                .color_write_mask(vk::ColorComponentFlags::RGBA),
            Blend::Additive => vk::PipelineColorBlendAttachmentState::default()
                .blend_enable(true)
                .src_color_blend_factor(vk::BlendFactor::ONE)
                .dst_color_blend_factor(vk::BlendFactor::ONE)
                .color_blend_op(vk::BlendOp::ADD)
                .src_alpha_blend_factor(vk::BlendFactor::ONE)
                .dst_alpha_blend_factor(vk::BlendFactor::ONE)
                .alpha_blend_op(vk::BlendOp::ADD)
                .color_write_mask(vk::ColorComponentFlags::RGBA),
            Blend::None => vk::PipelineColorBlendAttachmentState::default()
                .color_write_mask(vk::ColorComponentFlags::empty()),
        };
        let blend_attachments: Vec<_> = (0..desc.colour_attachments)
            .map(|i| {
                if desc.colour_writes & (1 << i) != 0 {
                    blend_attachment
                } else {
                    blend_attachment.color_write_mask(vk::ColorComponentFlags::empty())
                }
            })
            .collect();
        let blend =
            vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
        let mut dynamic_states = vec![vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        if desc.stencil_equal {
            dynamic_states.push(vk::DynamicState::STENCIL_REFERENCE);
        }
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(desc.layout)
            .render_pass(desc.render_pass)
            .subpass(0);
        // SAFETY: every state the pipeline references outlives the call; the shader
        // modules may be destroyed once the pipeline exists.
        let result = unsafe {
            self.device
                .create_graphics_pipelines(vk::PipelineCache::null(), &[info], None)
        };
        drop((fs, vs));
        let pipeline = result
            .map_err(|(_, r)| r)
            .check("vkCreateGraphicsPipelines")?[0];
        self.name(pipeline, desc.name);
        Ok(pipeline)
    }

    pub fn create_compute_pipeline(
        &self,
        code: &[u32],
        layout: vk::PipelineLayout,
        name: &str,
    ) -> Result<vk::Pipeline> {
        self.creation("vkCreateComputePipelines")?;
        let module = self.create_shader_module(code, &format!("{name}: compute shader"))?;
        let module = self.shader_module_guard(module);
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(*module)
            .name(ENTRY);
        let info = vk::ComputePipelineCreateInfo::default()
            .stage(stage)
            .layout(layout);
        // SAFETY: the create info outlives the call; the module may go once it returns.
        let result = unsafe {
            self.device
                .create_compute_pipelines(vk::PipelineCache::null(), &[info], None)
        };
        drop(module);
        let pipeline = result
            .map_err(|(_, r)| r)
            .check("vkCreateComputePipelines")?[0];
        self.name(pipeline, name);
        Ok(pipeline)
    }

    pub fn create_pipeline_layout(
        &self,
        set_layouts: &[vk::DescriptorSetLayout],
        push_constant_bytes: u32,
        name: &str,
    ) -> Result<vk::PipelineLayout> {
        self.creation("vkCreatePipelineLayout")?;
        let ranges = [vk::PushConstantRange {
            stage_flags: ALL_STAGES,
            offset: 0,
            size: push_constant_bytes,
        }];
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(set_layouts)
            .push_constant_ranges(if push_constant_bytes > 0 {
                &ranges
            } else {
                &[]
            });
        // SAFETY: valid create info.
        let layout = unsafe { self.device.create_pipeline_layout(&info, None) }
            .check("vkCreatePipelineLayout")?;
        self.name(layout, name);
        Ok(layout)
    }

    /// A descriptor set layout whose bindings are visible to both stages; `(type, count)`
    /// per binding, numbered from 0.
    pub fn create_descriptor_set_layout(
        &self,
        bindings: &[(vk::DescriptorType, u32)],
        name: &str,
    ) -> Result<vk::DescriptorSetLayout> {
        self.creation("vkCreateDescriptorSetLayout")?;
        let bindings: Vec<_> = bindings
            .iter()
            .enumerate()
            .map(|(i, &(ty, count))| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(ty)
                    .descriptor_count(count)
                    .stage_flags(ALL_STAGES)
            })
            .collect();
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
        // SAFETY: valid create info.
        let layout = unsafe { self.device.create_descriptor_set_layout(&info, None) }
            .check("vkCreateDescriptorSetLayout")?;
        self.name(layout, name);
        Ok(layout)
    }

    /// A pool holding exactly `sets` sets of `bindings`, and the sets.
    pub fn create_descriptor_sets(
        &self,
        layout: vk::DescriptorSetLayout,
        bindings: &[(vk::DescriptorType, u32)],
        sets: u32,
        name: &str,
    ) -> Result<(vk::DescriptorPool, Vec<vk::DescriptorSet>)> {
        self.creation("vkCreateDescriptorPool")?;
        let sizes: Vec<_> = bindings
            .iter()
            .map(|&(ty, count)| vk::DescriptorPoolSize {
                ty,
                descriptor_count: count * sets,
            })
            .collect();
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(sets)
            .pool_sizes(&sizes);
        // SAFETY: valid create info.
        let pool = unsafe { self.device.create_descriptor_pool(&info, None) }
            .check("vkCreateDescriptorPool")?;
        let pool = Guard::new(pool, |pool| self.destroy_descriptor_pool(pool));
        self.name(*pool, name);
        let layouts = vec![layout; sets as usize];
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(*pool)
            .set_layouts(&layouts);
        // SAFETY: the pool was sized for exactly these sets.
        let sets = unsafe { self.device.allocate_descriptor_sets(&alloc) }
            .check("vkAllocateDescriptorSets")?;
        for (i, s) in sets.iter().enumerate() {
            self.name(*s, &format!("{name} #{i}"));
        }
        Ok((pool.keep(), sets))
    }

    pub fn create_sampler(&self, filter: vk::Filter, name: &str) -> Result<vk::Sampler> {
        self.creation("vkCreateSampler")?;
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(filter)
            .min_filter(filter)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(0.0);
        // SAFETY: valid create info.
        let s = unsafe { self.device.create_sampler(&info, None) }.check("vkCreateSampler")?;
        self.name(s, name);
        Ok(s)
    }
}
