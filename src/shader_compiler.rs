//! Shaders at run time, for the viewer's hot reload: the build's SPIR-V
//! ([`ShaderSet::built_in`]) or `glsl/` compiled again with shaderc
//! ([`ShaderSet::compile`]), from the same table, defines and options as `build.rs`
//! (`src/shader_sources.rs`, included by both).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use glslang_link as _;

mod table {
    include!("shader_sources.rs");
}

pub use table::{SHADERS, compile_shader};

/// The SPIR-V of every shader the renderer uses, by output name (`composite.frag`).
#[derive(Clone)]
pub struct ShaderSet {
    spirv: HashMap<&'static str, Vec<u32>>,
}

impl ShaderSet {
    /// The shaders `build.rs` compiled into the binary.
    pub fn built_in() -> Self {
        Self {
            spirv: crate::shaders::ALL
                .iter()
                .map(|&(name, bytes)| (name, crate::passes::spirv(bytes)))
                .collect(),
        }
    }

    /// Compiles every shader from the sources in `glsl`. The error lists every shader
    /// that failed, each with glslang's message naming the file and line.
    pub fn compile(glsl: &Path) -> Result<Self, String> {
        let compiler =
            shaderc::Compiler::new().map_err(|e| format!("shaderc cannot be initialised: {e}"))?;
        let mut spirv = HashMap::new();
        let mut failed = Vec::new();
        for &(source, defines, name) in SHADERS {
            match compile_shader(&compiler, glsl, source, defines) {
                Ok(bytes) => match ash::util::read_spv(&mut std::io::Cursor::new(bytes)) {
                    Ok(words) => {
                        spirv.insert(name, words);
                    }
                    Err(e) => failed.push(format!("{source}: not SPIR-V: {e}")),
                },
                Err(e) => failed.push(e),
            }
        }
        if failed.is_empty() {
            Ok(Self { spirv })
        } else {
            Err(failed.join("\n"))
        }
    }

    /// These shaders with each fragment shader `X.frag` that has a floor variant
    /// (`X.floor.frag`) replaced by it: what `bench --floor` draws with.
    pub fn floor(&self) -> Self {
        let spirv = self
            .spirv
            .iter()
            .map(|(&name, words)| {
                let floor = name
                    .strip_suffix(".frag")
                    .and_then(|stem| self.spirv.get(format!("{stem}.floor.frag").as_str()));
                (name, floor.unwrap_or(words).clone())
            })
            .collect();
        Self { spirv }
    }

    /// The SPIR-V of shader `name`, as named in [`SHADERS`].
    pub fn get(&self, name: &str) -> Vec<u32> {
        self.spirv
            .get(name)
            .unwrap_or_else(|| panic!("no shader {name} in src/shader_sources.rs"))
            .clone()
    }
}

/// The `glsl/` folder of the source tree this binary was built from, if it is still there.
pub fn source_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("glsl");
    dir.is_dir().then_some(dir)
}

/// What changes when a file in `dir` changes: each file's name and modification time.
pub fn snapshot(dir: &Path) -> Vec<(PathBuf, Option<SystemTime>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| (e.path(), e.metadata().and_then(|m| m.modified()).ok()))
        .collect();
    files.sort();
    files
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sources_compile_at_run_time() {
        let dir = source_dir().expect("the source tree's glsl/");
        let set = ShaderSet::compile(&dir).expect("glsl/ compiles");
        // Same table, defines and options as build.rs: the same SPIR-V.
        let built_in = ShaderSet::built_in();
        for &(_, _, name) in SHADERS {
            assert!(!set.get(name).is_empty(), "{name}");
            assert!(
                set.get(name) == built_in.get(name),
                "{name} differs from the build's"
            );
        }
    }

    #[test]
    fn the_floor_replaces_exactly_the_shaders_that_have_a_floor_variant() {
        let built_in = ShaderSet::built_in();
        let floor = built_in.floor();
        let mut replaced = Vec::new();
        for &(_, _, name) in SHADERS {
            let variant = name
                .strip_suffix(".frag")
                .map(|stem| format!("{stem}.floor.frag"))
                .filter(|v| SHADERS.iter().any(|&(_, _, n)| n == v));
            match variant {
                Some(v) => {
                    assert!(floor.get(name) == built_in.get(&v), "{name} is not {v}");
                    assert!(floor.get(name) != built_in.get(name), "{name} unchanged");
                    replaced.push(name);
                }
                None => assert!(floor.get(name) == built_in.get(name), "{name} changed"),
            }
        }
        // Each raster pass's fragment shaders: refraction (with and without subgroups)
        // and the caustic map's three slab tests.
        for name in [
            "water.frag",
            "water_no_subgroups.frag",
            "caustic.frag",
            "caustic_discard.frag",
            "caustic_fitted.frag",
        ] {
            assert!(replaced.contains(&name), "{name} has no floor");
        }
    }

    #[test]
    fn a_broken_shader_names_its_file_and_line() {
        let dir = std::env::temp_dir().join(format!("caustics-broken-glsl-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let src = source_dir().expect("the source tree's glsl/");
        for (path, _) in snapshot(&src) {
            std::fs::copy(&path, dir.join(path.file_name().unwrap())).unwrap();
        }
        // Line 14 of composite.frag gets an undeclared name.
        let path = dir.join("composite.frag");
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines: Vec<&str> = text.lines().collect();
        lines.insert(13, "    float broken = no_such_variable;");
        std::fs::write(&path, lines.join("\n")).unwrap();

        let error = ShaderSet::compile(&dir)
            .err()
            .expect("the broken copy fails");
        let _ = std::fs::remove_dir_all(&dir);
        assert!(
            error.contains("composite.frag:14:") && error.contains("no_such_variable"),
            "{error}"
        );
        // Only the broken source's shader fails: composite.frag.
        let from_composite = SHADERS
            .iter()
            .filter(|&&(source, _, _)| source == "composite.frag")
            .count();
        assert_eq!(from_composite, 1);
        assert_eq!(
            error.lines().filter(|l| l.contains(": error:")).count(),
            from_composite,
            "{error}"
        );
    }
}
