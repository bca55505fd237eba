//! Empty on purpose: this crate exists for the link directives its build script emits.
//!
//! Debian 12's `libshaderc_combined.a` does not contain glslang and SPIRV-Tools, so any
//! binary that links `shaderc` (the renderer, and the build script that compiles `glsl/`)
//! must also link those static libraries. Depending on this crate adds them.
