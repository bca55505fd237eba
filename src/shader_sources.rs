// The shader table and the compiler settings shared by build.rs (which `include!`s this
// file) and the viewer's hot reload (`crate::shader_compiler`), so that both compile the
// same sources with the same defines and options. Plain items only: no inner attributes.

/// Every stage the renderer uses: (source, defines, output name).
pub const SHADERS: &[(&str, &[&str], &str)] = &[
    ("object.vert", &[], "object.vert"),
    // The same texels, without the surface's attributes: the composite's coverage.
    ("object.vert", &["COVERAGE"], "object_coverage.vert"),
    ("object.frag", &[], "object.frag"),
    ("object.frag", &["STENCIL_EXPORT"], "object_stencil.frag"),
    ("caustic.vert", &[], "caustic.vert"),
    ("caustic.vert", &["CLIPPED_BEAMS"], "caustic_clipped.vert"),
    ("caustic.frag", &[], "caustic.frag"),
    ("caustic.frag", &["SLAB_DISCARD"], "caustic_discard.frag"),
    ("caustic.vert", &["FITTED_PLANES"], "caustic_fitted.vert"),
    ("caustic.vert", &["FITTED_PLANES", "CLIPPED_BEAMS"], "caustic_fitted_clipped.vert"),
    ("caustic.frag", &["FITTED_PLANES"], "caustic_fitted.frag"),
    ("fullscreen.vert", &[], "fullscreen.vert"),
    ("composite.frag", &[], "composite.frag"),
    ("debug_view.frag", &[], "debug_view.frag"),
    ("water.vert", &[], "water.vert"),
    ("water_box.vert", &[], "water_box.vert"),
    ("water_surface.comp", &[], "water_surface.comp"),
    ("water.frag", &[], "water.frag"),
    ("water.frag", &["NO_SUBGROUPS"], "water_no_subgroups.frag"),
    // Caustics off: every object lit as under flat water.
    ("water.frag", &["CAUSTICS_OFF"], "water_uniform.frag"),
    ("water.frag", &["NO_SUBGROUPS", "CAUSTICS_OFF"], "water_no_subgroups_uniform.frag"),
    // The floor (`bench --floor`): each raster pass's fragment shader cut to the writes
    // and reads it cannot do without; `ShaderSet::floor` puts `X.floor.frag` for `X.frag`.
    ("water.frag", &["FLOOR"], "water.floor.frag"),
    ("water.frag", &["NO_SUBGROUPS", "FLOOR"], "water_no_subgroups.floor.frag"),
    ("caustic.frag", &["FLOOR"], "caustic.floor.frag"),
    ("caustic.frag", &["SLAB_DISCARD", "FLOOR"], "caustic_discard.floor.frag"),
    ("caustic.frag", &["FITTED_PLANES", "FLOOR"], "caustic_fitted.floor.frag"),
    ("wireframe.frag", &[], "wireframe.frag"),
    ("direct.vert", &[], "direct.vert"),
    ("direct.frag", &[], "direct.frag"),
    ("direct.vert", &["MIRRORED"], "mirrored.vert"),
    ("direct.frag", &["MIRRORED"], "mirrored.frag"),
    ("reflection_tiles.comp", &[], "reflection_tiles.comp"),
    ("sky.vert", &[], "sky.vert"),
    ("sky.frag", &[], "sky.frag"),
    ("slab_tiles.comp", &[], "slab_tiles.comp"),
    ("water_beams.comp", &[], "water_beams.comp"),
    ("beams.comp", &[], "beams.comp"),
    ("fit_planes.comp", &["FIT_CELLS"], "fit_cells.comp"),
    ("fit_planes.comp", &["FIT_MERGE"], "fit_merge.comp"),
    ("fit_planes.comp", &["FIT_RESIDUAL"], "fit_residual.comp"),
    ("fit_planes.comp", &["FIT_SELECT"], "fit_select.comp"),
    ("fit_planes.comp", &["FIT_RESET"], "fit_reset.comp"),
    ("fit_planes.comp", &["FIT_DRAWS"], "fit_draws.comp"),
    ("fitted_beams.comp", &["LIGHT_BOUNDS"], "fitted_light_bounds.comp"),
    ("leaf_keys.vert", &[], "leaf_keys.vert"),
    ("leaf_keys.frag", &[], "leaf_keys.frag"),
    ("fitted_beams.comp", &[], "fitted_beams.comp"),
    ("image_space_hits.comp", &[], "image_space_hits.comp"),
    ("image_space.vert", &[], "image_space.vert"),
    ("ripples.comp", &[], "ripples.comp"),
    ("ripples.comp", &["APPLY"], "ripples_apply.comp"),
    ("light_depth.vert", &[], "light_depth.vert"),
    ("light_depth.frag", &[], "light_depth.frag"),
    ("water_sunlit.comp", &[], "water_sunlit.comp"),
    ("visibility.comp", &[], "visibility.comp"),
];

/// Compiles `glsl/<source>` (read from `glsl`) with `defines` into SPIR-V bytes, as the
/// build does: Vulkan 1.2, optimised, warnings as errors, `#include` from `glsl`, and
/// every item of `src/gpu_shared.rs` defined as a macro. The
/// error is glslang's message, which names the file and line.
pub fn compile_shader(
    compiler: &shaderc::Compiler,
    glsl: &std::path::Path,
    source: &str,
    defines: &[&str],
) -> Result<Vec<u8>, String> {
    let path = glsl.join(source);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let kind = match path.extension().and_then(|e| e.to_str()) {
        Some("vert") => shaderc::ShaderKind::Vertex,
        Some("frag") => shaderc::ShaderKind::Fragment,
        Some("comp") => shaderc::ShaderKind::Compute,
        _ => return Err(format!("{}: unknown shader stage", path.display())),
    };
    let mut options =
        shaderc::CompileOptions::new().map_err(|e| format!("shaderc options: {e}"))?;
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_2 as u32,
    );
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    options.set_warnings_as_errors();
    for d in defines {
        options.add_macro_definition(d, None);
    }
    for (name, value) in crate::gpu_shared::macro_definitions() {
        options.add_macro_definition(&name, Some(&value));
    }
    let dir = glsl.to_path_buf();
    options.set_include_callback(move |requested, _, _, _| {
        let p = dir.join(requested);
        std::fs::read_to_string(&p)
            .map(|content| shaderc::ResolvedInclude {
                resolved_name: p.display().to_string(),
                content,
            })
            .map_err(|e| format!("cannot include {}: {e}", p.display()))
    });
    let display = path.display().to_string();
    compiler
        .compile_into_spirv(&text, kind, &display, "main", Some(&options))
        .map(|spirv| spirv.as_binary_u8().to_vec())
        .map_err(|e| match e {
            // "file:line: error: ..." lines, without shaderc's "compilation error:" heading.
            shaderc::Error::CompilationError(_, text) => text.trim_end().to_string(),
            other => format!("{display}: {other}"),
        })
}
