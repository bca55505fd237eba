use glslang_link as _;
fn main() {
    let c = shaderc::Compiler::new().unwrap();
    let src = std::fs::read_to_string("glsl/t.vert").unwrap();
    let r = c.compile_into_spirv(&src, shaderc::ShaderKind::Vertex, "t.vert", "main", None).unwrap();
    println!("cargo:warning=spirv {} words", r.as_binary().len());
}
