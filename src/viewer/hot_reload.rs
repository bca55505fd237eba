//! Shader hot reload: the shaders the renderer is built from, the source tree's `glsl/`
//! and its files as last seen, and the error of the last reload that failed. The viewer
//! rebuilds the renderer when [`HotReload::poll`] or a `reload` step gives a folder and
//! [`HotReload::compile`] succeeds.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use anyhow::Context as _;

use crate::shader_compiler::{self, ShaderSet};

/// How often the viewer looks for changed shader sources.
const SHADER_POLL: Duration = Duration::from_secs(1);

pub struct HotReload {
    /// The shaders the renderer is built from: the build's until a reload.
    pub shaders: ShaderSet,
    /// `glsl/` of the source tree, or `None` where it is gone (no hot reload).
    dir: Option<PathBuf>,
    files: Vec<(PathBuf, Option<SystemTime>)>,
    checked: Instant,
    /// The compiler's error from the last reload that failed, until one succeeds.
    error: Option<String>,
}

impl HotReload {
    /// Starts watching the source tree's `glsl/`, with the build's shaders.
    pub fn start() -> Self {
        let dir = shader_compiler::source_dir();
        match &dir {
            Some(dir) => log::info!("shader hot reload: watching {}", dir.display()),
            None => log::info!("shader hot reload off: the source tree's glsl/ is gone"),
        }
        Self {
            shaders: ShaderSet::built_in(),
            files: dir
                .as_deref()
                .map(shader_compiler::snapshot)
                .unwrap_or_default(),
            dir,
            checked: Instant::now(),
            error: None,
        }
    }

    /// Once a second: the folder to reload from when a file in it changed.
    pub fn poll(&mut self) -> Option<PathBuf> {
        let dir = self.dir.clone()?;
        if self.checked.elapsed() < SHADER_POLL {
            return None;
        }
        self.checked = Instant::now();
        let files = shader_compiler::snapshot(&dir);
        if files == self.files {
            return None;
        }
        self.files = files;
        Some(dir)
    }

    /// The folder to reload from now (the `reload` step), whether or not a file changed;
    /// what is there counts as seen.
    pub fn force(&mut self) -> anyhow::Result<PathBuf> {
        let dir = self
            .dir
            .clone()
            .context("script step reload: no hot reload (the source tree's glsl/ is gone)")?;
        self.files = shader_compiler::snapshot(&dir);
        Ok(dir)
    }

    /// Compiles every shader in `dir`; the compiler's message where one fails.
    pub fn compile(dir: &Path) -> Result<ShaderSet, String> {
        ShaderSet::compile(dir)
    }

    /// The renderer was rebuilt from the shaders compiled from `dir` since `started`.
    pub fn reloaded(&mut self, dir: &Path, started: Instant) {
        println!(
            "shaders reloaded from {} in {:.0} ms",
            dir.display(),
            started.elapsed().as_secs_f64() * 1e3
        );
        self.error = None;
    }

    /// A reload failed and the previous shaders stay: says so on stderr and keeps the
    /// error for the title.
    pub fn failed(&mut self, error: String) {
        eprintln!("shader reload failed, keeping the previous shaders:\n{error}");
        self.error = Some(error);
    }

    /// The first line of the last failed reload's error, until a reload succeeds.
    pub fn error_line(&self) -> Option<&str> {
        self.error.as_deref().and_then(|e| e.lines().next())
    }
}
