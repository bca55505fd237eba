//! Error metrics between a GPU frame and the CPU reference of the same frame.
//!
//! Caustic maps are compared texel by texel in each object's texture frame (both lay
//! their texels out the same way), after a box filter of `filter x filter` texels: the
//! reference is a photon estimate whose per-texel noise would otherwise swamp the
//! method's error, and the filter scale is stated beside every figure. A filtered cell
//! counts only where every one of its texels holds surface in both depth textures, so
//! silhouettes that the two rasterise differently by a texel do not count as error.
//!
//! Each figure comes with the reference's own noise at the same scale, estimated from
//! its two independent halves: for estimates `A` and `B` of half the photons each, the
//! full estimate `(A + B) / 2` has a standard deviation of `rms(A - B) / 2`.

use serde::Serialize;

/// Errors of one object's caustic map (`I_c`) against the reference's; NaN (null in
/// JSON) where there was nothing to compare.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct MapError {
    /// Filtered cells compared.
    pub cells: usize,
    /// Mean reference `I_c` over those cells.
    pub mean: f64,
    /// `rms(gpu - ref) / mean(ref)` over the cells.
    pub rel_rmse: f64,
    /// `mean(|gpu - ref| / max(ref, mean(ref) / 10))`: relative error per cell, with a
    /// floor so that cells in deep shadow do not divide by nearly zero.
    pub mare: f64,
    /// `flux(gpu) / flux(ref) - 1` over texels with surface in both: flux the GPU's map
    /// adds (positive) or loses (negative). Each texel's landed flux is its `I_c` times
    /// the reference's `landing` factor (its surface's area across mean sunlight), the
    /// same weight on both sides; silhouette texels, whose surface is nearly edge-on to
    /// `v_r`, have none. (The maps' second channels are not compared: off
    /// surfaces facing `v_r` the GPU's is flux per area of a plane, not landed flux.)
    pub flux_error: f64,
    /// The reference's noise in `rel_rmse` at the same scale.
    pub noise_rel_rmse: f64,
    /// The reference's noise in `mare` at the same scale.
    pub noise_mare: f64,
}

impl MapError {
    /// No comparison: every figure NaN.
    pub const NONE: MapError = MapError {
        cells: 0,
        mean: f64::NAN,
        rel_rmse: f64::NAN,
        mare: f64::NAN,
        flux_error: f64::NAN,
        noise_rel_rmse: f64::NAN,
        noise_mare: f64::NAN,
    };
}

/// One caustic map as the metrics read it: per texel `[I_c, flux per plane area]` and the
/// depth texture (`1` where no surface), `size x size`, row-major.
#[derive(Clone, Copy)]
pub struct MapView<'a> {
    pub size: u32,
    pub caustic: &'a [[f32; 2]],
    pub depth: &'a [f32],
}

/// Means of `value` over the `filter x filter` blocks of a `size x size` texture
/// (`size / filter` per side, row-major), `None` for a block with a texel outside `mask`.
pub fn block_means(
    size: u32,
    filter: u32,
    value: impl Fn(usize) -> f64,
    mask: impl Fn(usize) -> bool,
) -> Vec<Option<f64>> {
    let filter = filter.clamp(1, size.max(1));
    let cells = size / filter;
    let mut out = Vec::with_capacity((cells * cells) as usize);
    for cy in 0..cells {
        for cx in 0..cells {
            let mut sum = 0.0f64;
            let mut all = true;
            for y in cy * filter..(cy + 1) * filter {
                for x in cx * filter..(cx + 1) * filter {
                    let i = (y * size + x) as usize;
                    all &= mask(i);
                    sum += value(i);
                }
            }
            out.push(all.then(|| sum / (filter * filter) as f64));
        }
    }
    out
}

/// Box-filtered `I_c` (see [`block_means`]).
fn filtered(caustic: &[[f32; 2]], size: u32, filter: u32, mask: &[bool]) -> Vec<Option<f64>> {
    block_means(size, filter, |i| caustic[i][0] as f64, |i| mask[i])
}

/// One object's GPU map, the reference's map, and the reference's two halves.
#[derive(Clone, Copy)]
pub struct MapPair<'a> {
    pub gpu: MapView<'a>,
    pub reference: MapView<'a>,
    pub halves: [&'a [[f32; 2]]; 2],
    /// Per texel, landed flux per unit `I_c` and texel area (the reference's `landing`).
    pub landing: &'a [f32],
}

/// Compares every pair's GPU map against its reference at box-filter scale `filter`
/// texels, pooling the cells of all pairs (one pair: one object's error).
pub fn compare_maps(pairs: &[MapPair<'_>], filter: u32) -> MapError {
    let mut cells: Vec<(f64, f64, f64, f64)> = Vec::new();
    let (mut sum_gpu, mut sum_ref) = (0.0f64, 0.0f64);
    for p in pairs {
        assert_eq!(p.gpu.size, p.reference.size, "maps of different sizes");
        let size = p.gpu.size;
        let filter = filter.clamp(1, size);
        let mask: Vec<bool> = p
            .gpu
            .depth
            .iter()
            .zip(p.reference.depth)
            .map(|(g, r)| *g < 1.0 && *r < 1.0)
            .collect();
        let g = filtered(p.gpu.caustic, size, filter, &mask);
        let r = filtered(p.reference.caustic, size, filter, &mask);
        let a = filtered(p.halves[0], size, filter, &mask);
        let b = filtered(p.halves[1], size, filter, &mask);
        cells.extend((0..g.len()).filter_map(|i| Some((g[i]?, r[i]?, a[i]?, b[i]?))));
        for (i, m) in mask.iter().enumerate() {
            if *m {
                sum_gpu += (p.gpu.caustic[i][0] * p.landing[i]) as f64;
                sum_ref += (p.reference.caustic[i][0] * p.landing[i]) as f64;
            }
        }
    }
    let n = cells.len();
    let mean = cells.iter().map(|c| c.1).sum::<f64>() / n.max(1) as f64;
    if n == 0 || mean <= 0.0 {
        // Nothing to compare (or a dark reference): no figure, rather than a perfect one.
        return MapError {
            cells: n,
            mean,
            ..MapError::NONE
        };
    }
    let floor = mean / 10.0;
    let (mut sq, mut rel, mut noise_sq, mut noise_rel) = (0.0, 0.0, 0.0, 0.0);
    for &(g, r, a, b) in &cells {
        sq += (g - r).powi(2);
        rel += (g - r).abs() / r.max(floor);
        noise_sq += ((a - b) / 2.0).powi(2);
        noise_rel += ((a - b) / 2.0).abs() / r.max(floor);
    }
    MapError {
        cells: n,
        mean,
        rel_rmse: (sq / n as f64).sqrt() / mean,
        mare: rel / n as f64,
        flux_error: sum_gpu / sum_ref - 1.0,
        noise_rel_rmse: (noise_sq / n as f64).sqrt() / mean,
        noise_mare: noise_rel / n as f64,
    }
}

/// Errors of the final picture against the reference picture (both tone-mapped 8-bit
/// sRGB); NaN (null in JSON) without a reference picture.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ImageError {
    /// RMS difference of the sRGB values, in `[0, 1]`, over every channel of every pixel.
    pub rmse: f64,
    /// Mean FLIP error (NVIDIA's perceptual difference, 0 to 1), at the default 67
    /// pixels per degree (a 0.7 m monitor of 0.3 mm pixels).
    pub flip: f64,
    /// The reference's noise in `rmse`: `rmse(A, B) / 2` of its two halves.
    pub noise_rmse: f64,
    /// Mean FLIP between the reference's two halves: an upper bound of the FLIP its own
    /// noise causes (each half has half the photons).
    pub noise_flip: f64,
}

impl ImageError {
    /// No comparison: every figure NaN.
    pub const NONE: ImageError = ImageError {
        rmse: f64::NAN,
        flip: f64::NAN,
        noise_rmse: f64::NAN,
        noise_flip: f64::NAN,
    };
}

/// RMS difference of two sRGB images, in `[0, 1]`.
pub fn rmse(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions(), "images of different sizes");
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for (p, q) in a.pixels().zip(b.pixels()) {
        for c in 0..3 {
            sum += ((p[c] as f64 - q[c] as f64) / 255.0).powi(2);
            n += 1;
        }
    }
    (sum / n.max(1) as f64).sqrt()
}

fn flip_input(img: &image::RgbaImage) -> nv_flip::FlipImageRgb8 {
    let rgb: Vec<u8> = img.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect();
    nv_flip::FlipImageRgb8::with_data(img.width(), img.height(), &rgb)
}

/// FLIP's error map of `test` against `reference` and its mean.
pub fn flip(
    reference: &image::RgbaImage,
    test: &image::RgbaImage,
) -> (nv_flip::FlipImageFloat, f64) {
    assert_eq!(
        reference.dimensions(),
        test.dimensions(),
        "images of different sizes"
    );
    let map = nv_flip::flip(
        flip_input(reference),
        flip_input(test),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mean = nv_flip::FlipPool::from_image(&map).mean() as f64;
    (map, mean)
}

/// The picture's errors; `halves` are the reference's two half-photon pictures.
pub fn compare_images(
    gpu: &image::RgbaImage,
    reference: &image::RgbaImage,
    halves: [&image::RgbaImage; 2],
) -> ImageError {
    ImageError {
        rmse: rmse(gpu, reference),
        flip: flip(reference, gpu).1,
        noise_rmse: rmse(halves[0], halves[1]) / 2.0,
        noise_flip: flip(halves[0], halves[1]).1,
    }
}

/// Indices of the points on the Pareto front of `(cost, error)`, both to be small: the
/// points no other point beats in both. Sorted by cost.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in order {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

#[cfg(test)]
mod tests {
    use super::*;

    const ONES: [f32; 256] = [1.0; 256];

    fn view<'a>(size: u32, caustic: &'a [[f32; 2]], depth: &'a [f32]) -> MapView<'a> {
        MapView {
            size,
            caustic,
            depth,
        }
    }

    fn map(size: u32, f: impl Fn(u32, u32) -> f32) -> Vec<[f32; 2]> {
        (0..size * size)
            .map(|i| {
                let v = f(i % size, i / size);
                [v, v]
            })
            .collect()
    }

    #[test]
    fn identical_maps_have_no_error_and_known_errors_are_measured() {
        let size = 16;
        let depth = vec![0.5; (size * size) as usize];
        let r = map(size, |_, _| 2.0);
        let e = compare_maps(
            &[MapPair {
                gpu: view(size, &r, &depth),
                reference: view(size, &r, &depth),
                halves: [&r, &r],
                landing: &ONES,
            }],
            4,
        );
        assert_eq!(e.cells, 16);
        assert_eq!((e.rel_rmse, e.mare, e.flux_error), (0.0, 0.0, 0.0));
        // 10% too bright everywhere: every metric says 0.1.
        let g = map(size, |_, _| 2.2);
        let e = compare_maps(
            &[MapPair {
                gpu: view(size, &g, &depth),
                reference: view(size, &r, &depth),
                halves: [&r, &r],
                landing: &ONES,
            }],
            4,
        );
        assert!((e.rel_rmse - 0.1).abs() < 1e-6, "{e:?}");
        assert!((e.mare - 0.1).abs() < 1e-6 && (e.flux_error - 0.1).abs() < 1e-6);
        // Halves 20% above and below: the full estimate's noise is (a - b) / 2 = 20%.
        let a = map(size, |_, _| 2.4);
        let b = map(size, |_, _| 1.6);
        let e = compare_maps(
            &[MapPair {
                gpu: view(size, &r, &depth),
                reference: view(size, &r, &depth),
                halves: [&a, &b],
                landing: &ONES,
            }],
            4,
        );
        assert!((e.noise_rel_rmse - 0.2).abs() < 1e-6, "{e:?}");
    }

    #[test]
    fn the_filter_averages_out_a_pattern_finer_than_its_scale() {
        let size = 16;
        let depth = vec![0.5; (size * size) as usize];
        let r = map(size, |_, _| 1.0);
        let g = map(size, |x, _| if x % 2 == 0 { 1.5 } else { 0.5 });
        assert!(
            compare_maps(
                &[MapPair {
                    gpu: view(size, &g, &depth),
                    reference: view(size, &r, &depth),
                    halves: [&r, &r],
                    landing: &ONES,
                }],
                1
            )
            .rel_rmse
                > 0.49
        );
        assert!(
            compare_maps(
                &[MapPair {
                    gpu: view(size, &g, &depth),
                    reference: view(size, &r, &depth),
                    halves: [&r, &r],
                    landing: &ONES,
                }],
                2
            )
            .rel_rmse
                < 1e-6
        );
    }

    #[test]
    fn cells_without_surface_in_either_map_do_not_count() {
        let size = 8;
        let mut depth = vec![0.5; 64];
        depth[0] = 1.0;
        let full = vec![0.5; 64];
        let r = map(size, |_, _| 1.0);
        let g = map(size, |x, y| if x < 2 && y < 2 { 100.0 } else { 1.0 });
        let pair = MapPair {
            gpu: view(size, &g, &depth),
            reference: view(size, &r, &full),
            halves: [&r, &r],
            landing: &ONES,
        };
        let e = compare_maps(&[pair], 2);
        assert_eq!(e.cells, 15);
        assert_eq!(e.rel_rmse, 0.0);
    }

    #[test]
    fn nothing_to_compare_gives_no_figure_not_a_perfect_one() {
        let depth = vec![1.0; 16];
        let r = map(4, |_, _| 1.0);
        let pair = MapPair {
            gpu: view(4, &r, &depth),
            reference: view(4, &r, &depth),
            halves: [&r, &r],
            landing: &ONES,
        };
        let e = compare_maps(&[pair], 2);
        assert_eq!(e.cells, 0);
        assert!(e.rel_rmse.is_nan() && e.flux_error.is_nan());
    }

    #[test]
    fn pareto_front_keeps_only_unbeaten_points() {
        let pts = [(1.0, 0.5), (2.0, 0.6), (3.0, 0.2), (0.5, 0.9), (4.0, 0.2)];
        assert_eq!(pareto_front(&pts), vec![3, 0, 2]);
    }

    #[test]
    fn flip_of_an_image_against_itself_is_zero_and_grows_with_difference() {
        let a = image::RgbaImage::from_pixel(32, 32, image::Rgba([100, 120, 140, 255]));
        let mut b = a.clone();
        assert!(flip(&a, &b).1 < 1e-6);
        for p in b.pixels_mut().step_by(3) {
            p[0] = 255;
        }
        let (_, f) = flip(&a, &b);
        assert!(f > 0.05, "{f}");
        assert!(rmse(&a, &b) > 0.1);
    }
}
