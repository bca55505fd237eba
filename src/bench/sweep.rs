//! The sweep of `caustics bench`: the points, every combination of the values given on
//! each axis, and their measurement one after another on one device.

use crate::capture::FrameCapture;
use crate::passes::{Method, PlaneChoice, Planes, Settings};
use crate::scene::Scene;
use crate::vk::Context;

use super::{Config, Measurement, Run, measure};

/// The values of each axis of a sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// Objects in the scene (see [`super::with_objects`]).
    pub objects: Vec<usize>,
    pub sizes: Vec<[u32; 2]>,
    pub texture_sizes: Vec<u32>,
    pub water_grids: Vec<u32>,
    pub methods: Vec<Method>,
    /// Even plane counts, and `auto` once per tolerance.
    pub planes: Vec<Planes>,
    /// The tolerances (texels) of the `auto` points.
    pub tolerances: Vec<f32>,
    /// The `auto` points' plane budget.
    pub budget: u32,
    /// Light visibility at every point (off: the paper's model, `--no-shadows`).
    pub shadows: bool,
    /// The water's reflection at every point (off: the paper's picture,
    /// `--no-reflection`).
    pub reflection: bool,
    /// Each point measured again at its floor (`--floor`), right after it.
    pub floor: bool,
}

impl Sweep {
    /// The plane axis: each even count, and `auto` at each tolerance, in the order given.
    fn plane_settings(&self) -> Vec<Settings> {
        plane_settings(
            Settings::default(),
            &self.planes,
            &self.tolerances,
            self.budget,
        )
    }

    /// Every combination of the axes' values, the object count outermost, then output
    /// size, texture size, water grid and method, the plane count innermost (the order
    /// of the results files). The first combination whose settings are invalid fails.
    pub fn configs(&self) -> anyhow::Result<Vec<Config>> {
        let mut configs = Vec::new();
        for &objects in &self.objects {
            for &size in &self.sizes {
                for &texture_size in &self.texture_sizes {
                    for &water_grid in &self.water_grids {
                        for &method in &self.methods {
                            for settings in self.plane_settings() {
                                let settings = Settings {
                                    method,
                                    size,
                                    texture_size,
                                    water_grid,
                                    ..settings
                                };
                                settings.validate()?;
                                let config = Config {
                                    settings,
                                    objects,
                                    shadows: self.shadows,
                                    reflection: self.reflection,
                                    floor: false,
                                };
                                configs.push(config);
                                if self.floor {
                                    configs.push(Config {
                                        floor: true,
                                        ..config
                                    });
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(configs)
    }
}

/// `base` at every point of a plane axis: each even count of `planes`, and each `auto`
/// once per tolerance of `tolerances` (with `budget`), in the order given. Shared by
/// `bench` and `accuracy`.
pub fn plane_settings(
    base: Settings,
    planes: &[Planes],
    tolerances: &[f32],
    budget: u32,
) -> Vec<Settings> {
    planes
        .iter()
        .flat_map(|&planes| match planes {
            Planes::Even(_) => vec![base.with_planes(planes, PlaneChoice::default())],
            Planes::Auto => tolerances
                .iter()
                .map(|&tolerance| base.with_planes(planes, PlaneChoice { tolerance, budget }))
                .collect(),
        })
        .collect()
}

/// What [`measure_all`] reports as it goes, for a progress bar.
#[derive(Clone, Copy, Debug)]
pub enum Progress<'a> {
    /// This point starts.
    Point(&'a Config),
    /// One of the [`steps`] is done.
    Step,
}

/// The steps [`measure_all`] reports over `configs`: every frame, warm-up included, or
/// one per point when `run.duration` times the points (their frame counts are not known
/// ahead).
pub fn steps(configs: &[Config], run: &Run) -> u64 {
    if run.duration.is_some() {
        configs.len() as u64
    } else {
        (u64::from(run.warmup) + u64::from(run.frames)) * configs.len() as u64
    }
}

/// Measures every point of `configs`, in order, on `ctx`; `run.capture_frame` counts
/// frames over the whole sweep.
pub fn measure_all(
    ctx: &Context,
    scene: &Scene,
    configs: &[Config],
    run: &Run,
    capture: &mut Option<FrameCapture>,
    mut progress: impl FnMut(Progress<'_>),
) -> anyhow::Result<Vec<Measurement>> {
    let by_frame = run.duration.is_none();
    let mut results = Vec::new();
    let mut frame_counter = 0u64;
    for config in configs {
        progress(Progress::Point(config));
        let m = measure(
            ctx,
            scene,
            *config,
            run,
            capture,
            &mut frame_counter,
            || {
                if by_frame {
                    progress(Progress::Step);
                }
            },
        )?;
        if !by_frame {
            progress(Progress::Step);
        }
        results.push(m);
    }
    Ok(results)
}
