//! What `caustics reference` writes about one reference: the image and every map's
//! caustic and depth files, `reference.json` (the settings, the flux budget and each
//! map's noise), and the report it prints.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::output::{self, Staged};
use crate::passes::Settings;

use super::{Flux, Reference};

/// What reference.json holds about each map.
#[derive(Serialize)]
pub struct ReferenceMapSummary<'a> {
    pub name: &'a str,
    pub size: u32,
    /// Texels with a visible surface.
    pub visible_texels: usize,
    /// Mean I_c over the visible texels (E0 units).
    pub mean_intensity: f64,
    /// rms(A - B) / 2 / mean over the visible texels: the full estimate's relative
    /// noise at texel scale.
    pub relative_noise: f64,
    /// Flux landed in the map, E0 m^2.
    pub flux: f64,
    pub files: Vec<String>,
}

/// reference.json: how the reference was made, what it measured and the files written.
#[derive(Serialize)]
pub struct ReferenceSummary<'a> {
    /// The scene file, or "default" for the embedded scene.
    pub scene: String,
    pub time: f32,
    pub settings: &'a Settings,
    pub photons: u64,
    pub seed: u64,
    pub radius_m: f32,
    pub seconds: f64,
    pub flux: &'a Flux,
    pub flux_imbalance: f64,
    pub maps: Vec<ReferenceMapSummary<'a>>,
    /// The image's file, when the reference has an image.
    pub image: Option<String>,
}

impl<'a> ReferenceSummary<'a> {
    /// Stages `r`'s files into `dir`: reference.png (when `r` has an image), then each
    /// map's caustic and depth files; the summary of `r`, the reference of the frame at
    /// `time` made with `settings` from the scene file `scene` (the embedded scene where
    /// `None`).
    pub fn stage(
        staged: &mut Staged,
        dir: &Path,
        scene: Option<&Path>,
        time: f32,
        settings: &'a Settings,
        r: &'a Reference,
    ) -> anyhow::Result<Self> {
        let image = match &r.image {
            Some(img) => {
                let path = dir.join("reference.png");
                staged.image(&path, &img.srgb)?;
                Some(path.display().to_string())
            }
            None => None,
        };
        let mut maps = Vec::new();
        for m in &r.maps {
            let mut files = output::write_caustic_map(staged, dir, &m.name, m.size, &m.caustic)?;
            files.extend(output::write_depth_texture(
                staged, dir, &m.name, m.size, &m.depth,
            )?);
            let (mean, noise) = m.noise();
            maps.push(ReferenceMapSummary {
                name: &m.name,
                size: m.size,
                visible_texels: m.depth.iter().filter(|d| **d < 1.0).count(),
                mean_intensity: mean,
                relative_noise: noise,
                flux: m.flux,
                files,
            });
        }
        Ok(ReferenceSummary {
            scene: scene.map_or_else(|| "default".to_string(), |p| p.display().to_string()),
            time,
            settings,
            photons: r.photons,
            seed: r.seed,
            radius_m: r.radius,
            seconds: r.seconds,
            flux: &r.flux,
            flux_imbalance: r.flux.imbalance(),
            maps,
            image,
        })
    }

    /// The lines `caustics reference` prints: the run, the flux budget, then each map.
    pub fn report(&self) -> String {
        let mut out = String::new();
        let f = self.flux;
        // Writing into a String cannot fail.
        let _ = writeln!(
            out,
            "reference t = {} s, {} photons (seed {}), textures {}^2, water {}^2, radius {:.4} m: {:.1} s",
            self.time,
            self.photons,
            self.seed,
            self.settings.texture_size,
            self.settings.water_grid,
            self.radius_m,
            self.seconds
        );
        let _ = writeln!(
            out,
            "  flux (E0 m^2): emitted {:.4} = shadowed {:.4} + absorbed {:.4} + missed {:.4} + hidden {:.4} + in maps {:.4} (imbalance {:.1e}); Fresnel-reflected {:.4}",
            f.emitted,
            f.shadowed_above_water,
            f.absorbed,
            f.missed,
            f.hidden,
            f.in_maps,
            f.imbalance(),
            f.reflected
        );
        for m in &self.maps {
            let _ = writeln!(
                out,
                "  {:<12} mean I_c {:.4} over {} texels, relative noise {:.3}, flux {:.4}",
                m.name, m.mean_intensity, m.visible_texels, m.relative_noise, m.flux
            );
        }
        out
    }

    /// Stages reference.json into `dir`.
    pub fn stage_json(&self, staged: &mut Staged, dir: &Path) -> anyhow::Result<()> {
        staged.write(
            &dir.join("reference.json"),
            serde_json::to_string_pretty(self)?,
        )
    }
}
