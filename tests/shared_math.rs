//! The shared math of `glsl/common.glsl`, run in a compute shader
//! (`tests/shaders/shared_math.comp`) on a table of inputs, against its CPU twins in
//! `src/optics.rs`: every output to 1e-5 relative, or to 1e-5 of the scale of the
//! operands where a value near zero comes from cancellation (each tolerance says which).
//!
//! Compared, per case: `refract` (GLSL's own, which `water_beam` uses; total internal
//! reflection gives the zero vector where `optics::refract` gives `None`),
//! `fresnel_reflectance`, `to_texture`, `slab_of`, `plane_depth`, `texel_area`,
//! `area_across`, `water_beam` and `crest_sunlit` (against `Beam::new`'s rays and the
//! sunlit share), `meet_plane`, `caustic_corner` with `beam_flux_of`'s flux (both
//! receivers and both paths, against
//! `Beam::caustic_corner`, and on the plane's regular path also against
//! `Beam::intensity`), and `tone_map` (against `passes::tone_map`).
//!
//! Differences on purpose: the GPU's `meet_plane` extends the rays both ways (a plane
//! met above the water, s < 0, is clipped later), where `Beam::meet_plane` gives `None`;
//! there only its flag and the sign of some `s` are checked.
//!
//! Not compared: `albedo_at` (its twin, `reference::image::albedo_at`, is private to the
//! crate); `slab_tile_word`, `beam_list_start`, `clipped_triangles` and `lands_on_slab`
//! (buffer bookkeeping with no CPU twin); `planes`, `caustics_on` and `refraction_on`
//! (they read a `frame` field). `mean_transmitted`, `TextureFrame::new` and `to_world`
//! have no GLSL twin: the CPU hands their results to the shaders.
//!
//! Random cases where a function jumps or is ill-conditioned (`A_d` at a texel's area, a
//! splat's centroid on a texel edge, the onset of total internal reflection, slivers,
//! grazing light) are redrawn: there the two sides may rightly differ. Slab boundaries
//! need no care: `z * n` is one correctly rounded product on both.

mod common;

use bytemuck::{Pod, Zeroable};
use caustics::gpu_shared::MAX_OBJECTS;
use caustics::optics::{self, Beam, TextureFrame};
use caustics::passes::{FrameUniforms, GpuObjectFrame};
use caustics::vk::{self, DescriptorWrite, MemoryLocation, Recorder};
use glam::Vec3;

const REL: f32 = 1e-5;
const RANDOM_CASES: usize = 200;
const LOCAL_SIZE: u32 = 64;
/// The sky colour of every case's frame.
const SKY: [f32; 3] = [0.5, 0.7, 1.0];

/// `Case` of the test shader (std430: vec4s only).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuCase {
    incident: [f32; 4],
    normal: [f32; 4],
    scalars: [f32; 4],
    ints: [u32; 4],
    point: [f32; 4],
    q: [[f32; 4]; 3],
    t: [[f32; 4]; 3],
    receiver: [f32; 4],
    colour: [f32; 4],
}

/// `Result` of the test shader.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuResult {
    refracted: [f32; 4],
    scalars: [f32; 4],
    ints: [u32; 4],
    texture: [f32; 4],
    met: [[f32; 4]; 3],
    loaded_p: [[f32; 4]; 3],
    loaded_t: [[f32; 4]; 3],
    corner: [f32; 4],
    tone: [f32; 4],
    sky: [f32; 4],
}

const _: () = {
    use std::mem::size_of;
    assert!(size_of::<GpuCase>() == 13 * 16);
    assert!(size_of::<GpuResult>() == 16 * 16);
    assert!(size_of::<FrameUniforms>() == 480);
    assert!(size_of::<GpuObjectFrame>() == 8 * 16);
};

/// What `frame` holds for one group of cases: one uniform buffer and dispatch each.
#[derive(Clone, Copy)]
struct Setting {
    light: Vec3,
    e0: f32,
    eta: f32,
    absorption: f32,
    fresnel: bool,
    size: u32,
}

fn settings() -> [Setting; 4] {
    [
        Setting {
            light: Vec3::new(0.3, -1.0, 0.2).normalize(),
            e0: 1.0,
            eta: 1.333,
            absorption: 0.0,
            fresnel: false,
            size: 256,
        },
        Setting {
            light: Vec3::new(-0.2, -1.0, 0.4).normalize(),
            e0: 2.5,
            eta: 1.333,
            absorption: 0.3,
            fresnel: true,
            size: 512,
        },
        // The sun straight down: normal incidence on flat water.
        Setting {
            light: Vec3::NEG_Y,
            e0: 1.0,
            eta: 1.5,
            absorption: 1.0,
            fresnel: true,
            size: 64,
        },
        // A low sun.
        Setting {
            light: Vec3::new(0.9, -0.25, 0.1).normalize(),
            e0: 0.7,
            eta: 1.2,
            absorption: 0.05,
            fresnel: false,
            size: 2048,
        },
    ]
}

/// One input record on the CPU side.
#[derive(Clone, Debug)]
struct Case {
    name: String,
    group: usize,
    incident: Vec3,
    normal: Vec3,
    refract_eta: f32,
    cos_i: f32,
    fresnel_eta: f32,
    z: f32,
    slabs: u32,
    k: u32,
    planes: u32,
    point: Vec3,
    frame: TextureFrame,
    water: [Vec3; 3],
    normals: [Vec3; 3],
    lit: [f32; 3],
    depth: f32,
    q: [Vec3; 3],
    s: [f32; 3],
    corner: usize,
    surface: Option<Vec3>,
    colour: Vec3,
}

impl Case {
    fn sunlit(&self) -> f32 {
        (self.lit[0] + self.lit[1] + self.lit[2]) / 3.0
    }

    /// The edge rays, `t_i = refract(L, n_i, 1/eta)` (never reflected from air).
    fn rays(&self, set: &Setting) -> [Vec3; 3] {
        self.normals
            .map(|n| optics::refract(set.light, n, 1.0 / set.eta).expect("air to water"))
    }

    /// The beam's geometry only, for `meet_plane` (also of a degenerate triangle).
    fn geometry(&self, set: &Setting) -> Beam {
        Beam {
            corners: self.water,
            rays: self.rays(set),
            flux: 0.0,
        }
    }

    fn beam(&self, set: &Setting) -> Option<Beam> {
        Beam::new(
            self.water,
            self.normals,
            self.sunlit(),
            set.light,
            set.e0,
            set.eta,
            set.fresnel,
        )
    }

    /// Sets the receiver triangle to where the beam meets plane `depth`, if it does.
    fn on_plane(mut self, set: &Setting, depth: f32) -> Option<Case> {
        self.depth = depth;
        let (q, s) = self.geometry(set).meet_plane(self.frame.v, depth)?;
        self.q = q;
        self.s = s;
        Some(self)
    }

    fn named(mut self, name: &str) -> Case {
        self.name = name.to_string();
        self
    }

    /// Why the two sides may rightly differ on this case, if they may.
    fn ill_conditioned(&self, set: &Setting) -> Option<&'static str> {
        let k = 1.0 - self.refract_eta.powi(2) * (1.0 - self.normal.dot(self.incident).powi(2));
        if k.abs() < 1e-3 {
            return Some("refraction at the onset of total internal reflection");
        }
        let c = self.cos_i.clamp(0.0, 1.0);
        let sin_t2 = (1.0 - c * c) / self.fresnel_eta.powi(2);
        if (1.0 - sin_t2).abs() < 1e-3 {
            return Some("Fresnel at the critical angle");
        }
        let v = self.frame.v;
        let (a, b) = (self.q[1] - self.q[0], self.q[2] - self.q[0]);
        let area_d = optics::area_across(self.q, v);
        if area_d < 1e-3 * 0.5 * a.length() * b.length() {
            return Some("a sliver receiver triangle");
        }
        let beam = self.beam(set)?;
        if beam.flux <= 0.0 {
            return None;
        }
        let w = (self.water[1] - self.water[0]).cross(self.water[2] - self.water[0]);
        if -w.normalize().dot(set.light) < 0.02 {
            return Some("sunlight grazing the water triangle");
        }
        let texel = self.frame.texel_area([set.size, set.size]);
        if (area_d / texel - 1.0).abs() < 1e-3 {
            return Some("A_d at a texel's area");
        }
        let t = if area_d >= texel {
            beam.rays[self.corner]
        } else {
            let centroid = self
                .frame
                .to_texture((self.q[0] + self.q[1] + self.q[2]) / 3.0);
            let x = centroid.truncate() * set.size as f32;
            let edge = (x - x.round()).abs();
            if edge.min_element() < 1e-3 {
                return Some("the splat's centroid on a texel edge");
            }
            (beam.rays[0] + beam.rays[1] + beam.rays[2]).normalize()
        };
        match self.surface {
            None if t.dot(v).abs() < 0.05 => Some("a ray grazing the plane"),
            Some(n) if n.dot(v).abs() < 0.02 => Some("a surface along v_r"),
            _ => None,
        }
    }

    fn gpu(&self, set: &Setting) -> GpuCase {
        let q4 = |j: usize| self.q[j].extend(self.s[j]).to_array();
        let t = self.rays(set);
        GpuCase {
            incident: self.incident.extend(self.refract_eta).to_array(),
            normal: self.normal.extend(self.cos_i).to_array(),
            scalars: [self.fresnel_eta, self.z, self.depth, self.sunlit()],
            ints: [
                self.slabs,
                self.k,
                self.planes,
                self.corner as u32 | (u32::from(self.surface.is_some()) << 2),
            ],
            point: self.point.extend(0.0).to_array(),
            q: [q4(0), q4(1), q4(2)],
            t: t.map(|t| t.extend(0.0).to_array()),
            receiver: self.surface.unwrap_or(Vec3::Y).extend(0.0).to_array(),
            colour: self.colour.extend(0.0).to_array(),
        }
    }
}

/// SplitMix64: a fixed sequence on every platform.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((self.next() >> 40) as f32 / (1u64 << 24) as f32)
    }

    fn below(&mut self, n: u32) -> u32 {
        (self.next() % n as u64) as u32
    }

    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            );
            if (0.1..1.0).contains(&v.length()) {
                return v.normalize();
            }
        }
    }

    fn tilted_up(&mut self, tilt: f32) -> Vec3 {
        Vec3::new(self.uniform(-tilt, tilt), 1.0, self.uniform(-tilt, tilt)).normalize()
    }
}

/// A box of points below the water, for a texture frame.
fn box_points(centre: Vec3, half: Vec3) -> Vec<Vec3> {
    (0..8)
        .map(|i| {
            let s = Vec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            centre + s * half
        })
        .collect()
}

/// A water triangle of size `r` around `centre`, counter-clockwise seen from above.
fn water_triangle(centre: Vec3, r: f32, turn: f32) -> [Vec3; 3] {
    [0.0f32, 1.0, 2.0].map(|j| {
        let a = turn + j * std::f32::consts::TAU / 3.0;
        // Clockwise in (x, z) is counter-clockwise seen from above (y up).
        centre + r * Vec3::new(a.cos(), 0.0, -a.sin())
    })
}

/// The hand-picked cases: a base and the edges around it.
fn table(sets: &[Setting; 4]) -> Vec<Case> {
    let set = &sets[0];
    let frame = TextureFrame::new(
        Vec3::new(0.0, 3.0, 4.0),
        &box_points(Vec3::new(0.0, -1.25, 0.0), Vec3::new(1.0, 0.75, 1.0)),
        set.eta,
    );
    let base = Case {
        name: String::new(),
        group: 0,
        incident: Vec3::new(0.6, -0.8, 0.0),
        normal: Vec3::Y,
        refract_eta: 1.0 / 1.333,
        cos_i: 0.7,
        fresnel_eta: 1.333,
        z: 0.35,
        slabs: 10,
        k: 3,
        planes: 10,
        point: frame.to_world(Vec3::new(0.3, 0.6, 0.4)),
        frame,
        water: [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 0.1),
            Vec3::new(0.1, 0.0, 0.0),
        ],
        normals: [Vec3::Y; 3],
        lit: [1.0; 3],
        depth: 0.0,
        q: [Vec3::ZERO; 3],
        s: [0.0; 3],
        corner: 0,
        surface: None,
        colour: Vec3::new(0.2, 1.0, 3.0),
    };
    let depth =
        |c: &Case, k: u32, n: u32| c.frame.min.z + optics::plane_depth(k, n) * c.frame.extent.z;
    let plane = |c: Case, k: u32, n: u32| {
        let (d, g) = (depth(&c, k, n), c.group);
        c.on_plane(&sets[g], d)
            .expect("the table's beams meet their planes")
    };
    let base = plane(base, 3, 10);
    let mut out = vec![base.clone().named("base: plane receiver, regular path")];
    let with = |name: &str, f: &dyn Fn(&mut Case)| {
        let mut c = base.clone().named(name);
        f(&mut c);
        c
    };
    out.push(with("normal incidence", &|c| {
        c.incident = Vec3::NEG_Y;
        c.cos_i = 1.0;
    }));
    out.push(with("grazing incidence", &|c| {
        c.incident = Vec3::new(1.0, -0.01, 0.0).normalize();
        c.cos_i = 0.0;
    }));
    out.push(with("total internal reflection", &|c| {
        c.incident = Vec3::new(0.8, 0.6, 0.0);
        c.normal = Vec3::NEG_Y;
        c.refract_eta = 1.333;
        c.cos_i = 0.3;
        c.fresnel_eta = 0.75;
    }));
    out.push(with("just inside the critical angle", &|c| {
        c.incident = Vec3::new(0.7, (1.0f32 - 0.49).sqrt(), 0.0);
        c.normal = Vec3::NEG_Y;
        c.refract_eta = 1.333;
        c.cos_i = 0.7;
        c.fresnel_eta = 0.8;
    }));
    out.push(with("Fresnel, index 1", &|c| c.fresnel_eta = 1.0));
    for (z, n, name) in [
        (0.0, 10, "slab 0 at z = 0"),
        (0.999_99, 10, "last slab just below z = 1"),
        (1.0, 10, "z = 1: no slab"),
        (-0.001, 10, "z < 0: no slab"),
        (0.3, 1, "one slab"),
        (0.999, 256, "slab 255 of 256"),
    ] {
        out.push(with(name, &|c| {
            c.z = z;
            c.slabs = n;
        }));
    }
    out.push(with("plane 0 of 1", &|c| {
        c.k = 0;
        c.planes = 1;
    }));
    out.push(with("plane 255 of 256", &|c| {
        c.k = 255;
        c.planes = 256;
    }));
    out.push(with("texture point outside the box", &|c| {
        c.point = c.frame.to_world(Vec3::new(-0.2, 1.3, 1.05));
    }));
    out.push(with("sunlit 0", &|c| c.lit = [0.0; 3]));
    out.push(with("sunlit 1/3", &|c| c.lit = [0.0, 1.0, 0.0]));
    out.push(with("sunlit 2/3", &|c| c.lit = [1.0, 0.0, 1.0]));
    out.push(with("sun behind the triangle (clockwise)", &|c| {
        c.water.swap(1, 2);
    }));
    out.push(with("degenerate water triangle", &|c| {
        c.water[2] = 0.5 * (c.water[0] + c.water[1]);
    }));
    out.push(with("folded beam (receiver flipped)", &|c| c.q.swap(1, 2)));
    out.push(with("at the water (s = 0)", &|c| c.s = [0.0; 3]));
    for corner in 0..3 {
        out.push(with(&format!("plane receiver, corner {corner}"), &|c| {
            c.corner = corner;
        }));
        out.push(with(
            &format!("surface receiver, floor, corner {corner}"),
            &|c| {
                c.corner = corner;
                c.surface = Some(Vec3::Y);
            },
        ));
    }
    out.push(with("surface receiver, tilted", &|c| {
        c.surface = Some(Vec3::new(0.5, 0.8, 0.3).normalize());
    }));
    let t0 = base.rays(set)[0];
    out.push(with(
        "surface receiver along the ray (MIN_CROSS_COS)",
        &|c| {
            c.surface = Some(t0.cross(Vec3::X).normalize());
        },
    ));
    out.push(with("surface receiver facing away", &|c| {
        c.surface = Some(Vec3::new(0.2, -1.0, 0.1).normalize());
    }));
    out.push(with("black and bright tone map", &|c| {
        c.colour = Vec3::new(0.0, 1e-4, 20.0);
    }));
    // The sky toward the sun (its disc), at 2 degrees (the aureole) and below the
    // horizon.
    let light = sets[0].light;
    out.push(with("sky: the sun's disc", &|c| c.incident = -light));
    let near_sun = (-light + 0.035 * light.any_orthonormal_vector()).normalize();
    out.push(with("sky: beside the sun", &|c| c.incident = near_sun));
    out.push(with("sky: below the horizon", &|c| {
        c.incident = Vec3::new(0.3, -0.2, 0.9).normalize();
    }));
    // Below a texel: the one-texel splat, each corner, on both receivers.
    let tiny = |c: &mut Case| {
        c.water = water_triangle(Vec3::new(0.031, 0.0, 0.017), 4e-4, 0.3);
        let (d, g) = (c.depth, c.group);
        *c = c.clone().on_plane(&sets[g], d).unwrap();
    };
    for corner in 0..3 {
        out.push(with(
            &format!("splat, plane receiver, corner {corner}"),
            &|c| {
                tiny(c);
                c.corner = corner;
            },
        ));
        out.push(with(
            &format!("splat, surface receiver, corner {corner}"),
            &|c| {
                tiny(c);
                c.corner = corner;
                c.surface = Some(Vec3::new(-0.3, 1.0, 0.2).normalize());
            },
        ));
    }
    out.push(with("splat, sunlit 0", &|c| {
        tiny(c);
        c.lit = [0.0; 3];
    }));
    // The other frames: Fresnel, absorption, straight-down sun and view, a low sun.
    for (g, name) in [
        (1, "Fresnel and absorption"),
        (2, "sun and view straight down"),
        (3, "low sun, large texture"),
    ] {
        let set = &sets[g];
        let eye = if g == 2 {
            Vec3::new(0.0, 5.0, 0.0)
        } else {
            Vec3::new(-2.0, 2.0, 1.0)
        };
        let frame = TextureFrame::new(
            eye,
            &box_points(Vec3::new(0.0, -1.0, 0.0), Vec3::new(0.8, 0.5, 0.8)),
            set.eta,
        );
        let mut c = base.clone().named(name);
        c.group = g;
        c.frame = frame;
        c.point = frame.to_world(Vec3::new(0.7, 0.2, 0.9));
        c.normals = [
            Vec3::new(0.1, 1.0, 0.0).normalize(),
            Vec3::Y,
            Vec3::new(0.0, 1.0, -0.15).normalize(),
        ];
        let c = plane(c, 7, 16);
        out.push(c.clone());
        let mut deep = c.clone().named(&format!("{name}, deep (s = 5)"));
        deep.s = [5.0, 5.2, 4.9];
        out.push(deep);
        let mut surf = c.clone().named(&format!("{name}, surface receiver"));
        surf.surface = Some(Vec3::new(0.3, 0.9, -0.2).normalize());
        out.push(surf);
    }
    // meet_plane: a plane above the water triangle, and a ray along the plane.
    let mut above = base.clone().named("plane met above the water (s < 0)");
    above.depth = base.water[0].dot(base.frame.v) - 0.5;
    out.push(above);
    let side_frame = TextureFrame::new(
        Vec3::new(0.0, -1.0, 5.0),
        &box_points(Vec3::new(0.0, -1.0, 0.0), Vec3::new(0.5, 0.3, 0.5)),
        sets[2].eta,
    );
    let mut side = base
        .clone()
        .named("ray along the plane (v_r level, sun down)");
    side.group = 2;
    side.frame = side_frame;
    side.point = side_frame.to_world(Vec3::splat(0.5));
    side.depth = side_frame.min.z + 0.5 * side_frame.extent.z;
    // A plane receiver would take the same ray along it: the surface's instead.
    side.surface = Some(Vec3::new(0.0, 0.6, 0.8));
    out.push(side);
    out
}

/// Random cases, redrawn where ill-conditioned.
fn random_cases(sets: &[Setting; 4], rng: &mut Rng, count: usize) -> Vec<Case> {
    let mut out = Vec::new();
    let mut redrawn = 0;
    while out.len() < count {
        let group = rng.below(4) as usize;
        let set = &sets[group];
        let eye = Vec3::new(
            rng.uniform(-3.0, 3.0),
            rng.uniform(1.0, 6.0),
            rng.uniform(-3.0, 3.0),
        );
        let centre = Vec3::new(
            rng.uniform(-1.5, 1.5),
            rng.uniform(-2.5, -0.6),
            rng.uniform(-1.5, 1.5),
        );
        let half = Vec3::new(
            rng.uniform(0.1, 1.5),
            rng.uniform(0.1, 0.5),
            rng.uniform(0.1, 1.5),
        );
        let frame = TextureFrame::new(eye, &box_points(centre, half), set.eta);
        let incident = rng.unit();
        let mut normal = rng.unit();
        if normal.dot(incident) > 0.0 {
            normal = -normal;
        }
        let water_centre = Vec3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-0.05, 0.05),
            rng.uniform(-1.0, 1.0),
        );
        let r = 10f32.powf(rng.uniform(-3.5, -0.7));
        let mut water = water_triangle(water_centre, r, rng.uniform(0.0, 6.3));
        for p in &mut water {
            p.y += rng.uniform(-0.3, 0.3) * r;
        }
        let normals = [0; 3].map(|_| rng.tilted_up(0.3));
        let lit = [0; 3].map(|_| if rng.below(7) == 0 { 0.0 } else { 1.0 });
        let planes = 1 + rng.below(64);
        let k = rng.below(planes);
        let slabs = 1 + rng.below(256);
        let case = Case {
            name: format!("random #{}", out.len()),
            group,
            incident,
            normal,
            refract_eta: rng.uniform(0.5, 2.0),
            cos_i: rng.uniform(0.0, 1.0),
            fresnel_eta: rng.uniform(0.6, 2.0),
            z: rng.uniform(-0.1, 1.1),
            slabs,
            k,
            planes,
            point: frame.to_world(Vec3::new(
                rng.uniform(-0.1, 1.1),
                rng.uniform(-0.1, 1.1),
                rng.uniform(-0.1, 1.1),
            )),
            frame,
            water,
            normals,
            lit,
            depth: 0.0,
            q: [Vec3::ZERO; 3],
            s: [0.0; 3],
            corner: rng.below(3) as usize,
            surface: (rng.below(2) == 0).then(|| rng.unit()),
            colour: Vec3::new(
                rng.uniform(0.0, 5.0),
                rng.uniform(0.0, 5.0),
                rng.uniform(0.0, 5.0),
            ),
        };
        let depth = frame.min.z + optics::plane_depth(k, planes) * frame.extent.z;
        match case.on_plane(set, depth) {
            Some(c) if c.ill_conditioned(set).is_none() => out.push(c),
            _ => redrawn += 1,
        }
    }
    println!("{count} random cases ({redrawn} ill-conditioned draws redrawn)");
    out
}

/// Comparisons, their failures, and the worst error seen as a share of each value's
/// scale.
#[derive(Default)]
struct Checker {
    failures: Vec<String>,
    /// The names of the cases that failed, in order, once each.
    failed_cases: Vec<String>,
    /// How many cases took each branch of the functions.
    branches: std::collections::BTreeMap<&'static str, usize>,
    compared: usize,
    worst: f32,
    worst_at: String,
}

impl Checker {
    fn note(&mut self, case: &str, what: &str, error: f32, scale: f32, gpu: String, cpu: String) {
        self.compared += 1;
        let relative = if scale > 0.0 { error / scale } else { error };
        if relative > self.worst {
            self.worst = relative;
            self.worst_at = format!("{case}: {what}");
        }
        // A NaN fails too.
        if relative.is_nan() || relative > REL {
            self.failures.push(format!(
                "{case}: {what}: GPU {gpu}, CPU {cpu} (error {relative:e} of its scale)"
            ));
            self.failed(case);
        }
    }

    fn failed(&mut self, case: &str) {
        if self.failed_cases.last().is_none_or(|c| c != case) {
            self.failed_cases.push(case.to_string());
        }
    }

    fn branch(&mut self, name: &'static str) {
        *self.branches.entry(name).or_default() += 1;
    }

    /// `gpu` against `cpu` to 1e-5 of the larger of their sizes and `floor`, the scale
    /// of the operands a value near zero cancelled from.
    fn scalar(&mut self, case: &str, what: &str, gpu: f32, cpu: f32, floor: f32) {
        let scale = gpu.abs().max(cpu.abs()).max(floor);
        self.note(
            case,
            what,
            (gpu - cpu).abs(),
            scale,
            format!("{gpu:e}"),
            format!("{cpu:e}"),
        );
    }

    /// Componentwise to 1e-5 of the larger vector's largest component (a direction's
    /// small components carry the rounding of its large ones) or of `floor`.
    fn vector(&mut self, case: &str, what: &str, gpu: &[f32], cpu: &[f32], floor: f32) {
        let size = |v: &[f32]| v.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        let scale = size(gpu).max(size(cpu)).max(floor);
        let error = gpu
            .iter()
            .zip(cpu)
            .fold(0.0f32, |m, (g, c)| m.max((g - c).abs()));
        self.note(
            case,
            what,
            error,
            scale,
            format!("{gpu:?}"),
            format!("{cpu:?}"),
        );
    }

    fn exact<T: PartialEq + std::fmt::Debug>(&mut self, case: &str, what: &str, gpu: T, cpu: T) {
        self.compared += 1;
        if gpu != cpu {
            self.failures
                .push(format!("{case}: {what}: GPU {gpu:?}, CPU {cpu:?}"));
            self.failed(case);
        }
    }
}

fn xyz(v: [f32; 4]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

fn compare(check: &mut Checker, c: &Case, set: &Setting, r: &GpuResult) {
    let name = c.name.as_str();
    // GLSL's refract gives the zero vector on total internal reflection.
    let refracted = optics::refract(c.incident, c.normal, c.refract_eta);
    check.branch(if refracted.is_some() {
        "refract: transmitted"
    } else {
        "refract: total internal reflection"
    });
    let refracted = refracted.unwrap_or(Vec3::ZERO);
    check.vector(
        name,
        "refract",
        &r.refracted[..3],
        &refracted.to_array(),
        0.0,
    );
    // Near zero (index near 1) the reflectance is the square of a cancelled difference:
    // below 1% to 1e-7 absolute.
    let fresnel = optics::fresnel_reflectance(c.cos_i, c.fresnel_eta);
    check.scalar(name, "fresnel_reflectance", r.scalars[0], fresnel, 0.01);
    check.scalar(
        name,
        "plane_depth",
        r.scalars[1],
        optics::plane_depth(c.k, c.planes),
        0.0,
    );
    let texel = c.frame.texel_area([set.size, set.size]);
    check.scalar(name, "texel_area", r.scalars[2], texel, 0.0);
    // |A_d| cancels from the edges' cross product: to 1e-5 of |a| |b| / 2.
    let (a, b) = (c.q[1] - c.q[0], c.q[2] - c.q[0]);
    let area = optics::area_across(c.q, c.frame.v);
    check.scalar(
        name,
        "area_across",
        r.scalars[3],
        area,
        0.5 * a.length() * b.length(),
    );
    check.branch(if optics::slab_of(c.z, c.slabs).is_some() {
        "slab_of: a slab"
    } else {
        "slab_of: none"
    });
    check.exact(
        name,
        "slab_of",
        r.ints[0],
        optics::slab_of(c.z, c.slabs).unwrap_or(c.slabs),
    );
    // Texture coordinates are differences of dot products offset by the box corner:
    // to 1e-5 of the texture's width (under a hundredth of a texel at 2048).
    let tex = c.frame.to_texture(c.point);
    check.vector(name, "to_texture", &r.texture[..3], &tex.to_array(), 1.0);
    check.scalar(name, "crest_sunlit", r.texture[3], c.sunlit(), 0.0);

    let rays = c.rays(set);
    for (j, t) in rays.iter().enumerate() {
        check.exact(name, "water_beam p", xyz(r.loaded_p[j]), c.water[j]);
        check.vector(
            name,
            "water_beam t",
            &r.loaded_t[j][..3],
            &t.to_array(),
            0.0,
        );
    }

    let v = c.frame.v;
    let parallel = rays.iter().any(|t| t.dot(v).abs() <= 1e-6);
    check.exact(name, "meet_plane ok", r.ints[1] != 0, !parallel);
    let met = c.geometry(set).meet_plane(v, c.depth);
    check.branch(match (&met, parallel) {
        (Some(_), _) => "meet_plane: met below the water",
        (None, false) => "meet_plane: met above the water",
        (None, true) => "meet_plane: a ray along the plane",
    });
    match met {
        Some((q, s)) => {
            for j in 0..3 {
                let d = rays[j].dot(v).abs();
                // s = (depth - p . v) / d cancels near s = 0: to 1e-5 of its terms.
                let terms = (c.depth.abs() + c.water[j].dot(v).abs()) / d;
                check.scalar(name, "meet_plane s", r.met[j][3], s[j], terms);
                let scale = c.water[j].length().max(s[j].abs());
                check.vector(
                    name,
                    "meet_plane q",
                    &r.met[j][..3],
                    &q[j].to_array(),
                    scale,
                );
            }
        }
        // The CPU stops where a ray is parallel or meets the plane above the water; the
        // GPU goes on with s < 0 for the clipping.
        None if !parallel => {
            let lowest = (0..3).map(|j| r.met[j][3]).fold(f32::MAX, f32::min);
            check.exact(name, "meet_plane: some s < 0", lowest < 0.0, true);
        }
        None => {}
    }

    let expected = c.beam(set).and_then(|beam| {
        beam.caustic_corner(
            &c.frame,
            set.size,
            c.q,
            c.s,
            c.corner,
            set.absorption,
            c.surface,
        )
    });
    check.branch(match (&expected, area >= texel, c.surface.is_some()) {
        (None, _, _) => "caustic_corner: nothing drawn",
        (Some(_), true, false) => "caustic_corner: regular, plane",
        (Some(_), true, true) => "caustic_corner: regular, surface",
        (Some(_), false, false) => "caustic_corner: splat, plane",
        (Some(_), false, true) => "caustic_corner: splat, surface",
    });
    if c.surface
        .is_some_and(|n| n.dot(rays[c.corner]).abs() < optics::MIN_CROSS_COS)
    {
        check.branch("caustic_corner: surface at MIN_CROSS_COS");
    }
    check.exact(
        name,
        "caustic_corner drawn",
        r.ints[2] != 0,
        expected.is_some(),
    );
    if let Some(e) = expected {
        let g = r.corner;
        check.vector(name, "caustic_corner tex", &g[..2], &e.tex.to_array(), 1.0);
        check.scalar(name, "caustic_corner intensity", g[2], e.intensity, 0.0);
        check.scalar(
            name,
            "caustic_corner plane_irradiance",
            g[3],
            e.plane_irradiance,
            0.0,
        );
        if c.surface.is_none() && area >= texel {
            let beam = c.beam(set).expect("drawn");
            let eq3 = beam.intensity(c.q, c.s, v, set.absorption, c.corner);
            check.scalar(
                name,
                "caustic_corner against Beam::intensity",
                g[2],
                eq3,
                0.0,
            );
        }
    } else {
        check.exact(name, "caustic_corner zeros", r.corner, [0.0; 4]);
    }

    // 1 - exp(-c) cancels near c = 0, where exp's few ulps of 1 remain: to 1e-6.
    let tone = caustics::passes::tone_map(c.colour);
    check.vector(name, "tone_map", &r.tone[..3], &tone.to_array(), 0.1);

    // The sky's aureole raises c to the 400th power: to 1e-5 of the sky's scale (1).
    let sky = optics::sky_radiance(c.incident.normalize(), Vec3::from(SKY), set.light) * set.e0;
    check.vector(name, "sky_radiance", &r.sky[..3], &sky.to_array(), 1.0);
}

/// Runs the test shader on `cases`, one dispatch per group, and reads its results.
fn run_on_gpu(sets: &[Setting; 4], cases: &[Case]) -> Vec<GpuResult> {
    // GPU-assisted validation as well: every buffer the shared functions read is
    // checked as they run.
    let ctx = common::context_gpu_assisted();
    let code = common::test_shader("shared_math.comp");

    let n = cases.len();
    let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
    let host = |bytes: usize, usage, location, name: &str| {
        ctx.create_buffer(bytes as u64, usage, location, name)
            .expect("buffer")
    };
    let mut uniforms: Vec<vk::Buffer> = Vec::new();
    for (g, set) in sets.iter().enumerate() {
        let in_group = cases.iter().filter(|c| c.group == g).count() as u32;
        let frame = FrameUniforms {
            view_proj: glam::Mat4::IDENTITY.to_cols_array_2d(),
            eye: [0.0, 3.0, 4.0, 0.0],
            light: set.light.extend(set.e0).to_array(),
            t_mean: optics::mean_transmitted(set.light, set.eta)
                .extend(0.1)
                .to_array(),
            water: [
                set.eta,
                set.absorption,
                if set.fresnel { 1.0 } else { 0.0 },
                -0.05,
            ],
            // w: the exposure `passes::tone_map` uses (1).
            sky: [SKY[0], SKY[1], SKY[2], 1.0],
            deep: [0.0, 0.1, 0.2, 0.05],
            counts: [16, n as u32, in_group, set.size],
            toggles: [1, 1, 0, 0],
            // The light frames: unused by the functions under test.
            sun: Zeroable::zeroed(),
            under_water: Zeroable::zeroed(),
            inverse_view_proj: glam::Mat4::IDENTITY.to_cols_array_2d(),
            mirror_view_proj: glam::Mat4::IDENTITY.to_cols_array_2d(),
            reflection: [1.0, 0.0, 1.0, 1.0],
            absorption: [set.absorption; 4],
        };
        let mut b = host(
            size_of::<FrameUniforms>(),
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
            &format!("shared math: frame {g}"),
        );
        b.write(bytemuck::bytes_of(&frame));
        uniforms.push(b);
    }
    let objects: Vec<GpuObjectFrame> = cases
        .iter()
        .map(|c| {
            let f = &c.frame;
            GpuObjectFrame {
                a: f.a.extend(f.min.x).to_array(),
                b: f.b.extend(f.min.y).to_array(),
                v: f.v.extend(f.min.z).to_array(),
                extent: f.extent.extend(0.0).to_array(),
                albedo: [0.8, 0.8, 0.8, 0.0],
                tiles: [0.0; 4],
                grout: [0.0; 4],
                plane: [0.0; 4],
            }
        })
        .collect();
    // Corner j of triangle i is vertex 3i + 2 - j: the indices are followed, not assumed.
    let mut vertices = vec![[0.0f32; 8]; 3 * n];
    let mut indices = vec![0u32; 3 * n];
    for (i, c) in cases.iter().enumerate() {
        for j in 0..3 {
            let vi = 3 * i + 2 - j;
            let (p, nrm) = (c.water[j], c.normals[j]);
            vertices[vi] = [p.x, p.y, p.z, 1.0, nrm.x, nrm.y, nrm.z, c.lit[j]];
            indices[3 * i + j] = vi as u32;
        }
    }
    let gpu_cases: Vec<GpuCase> = cases.iter().map(|c| c.gpu(&sets[c.group])).collect();
    let upload = |bytes: &[u8], name: &str| {
        let mut b = host(bytes.len(), storage, MemoryLocation::CpuToGpu, name);
        b.write(bytes);
        b
    };
    let objects = upload(bytemuck::cast_slice(&objects), "shared math: case frames");
    // The frame's object frames, which the shader does not read, bound as set 0 has them.
    let frame_objects = host(
        MAX_OBJECTS * std::mem::size_of::<GpuObjectFrame>(),
        vk::BufferUsageFlags::UNIFORM_BUFFER,
        MemoryLocation::CpuToGpu,
        "shared math: object frames",
    );
    let vertices = upload(
        bytemuck::cast_slice(&vertices),
        "shared math: water vertices",
    );
    let indices = upload(bytemuck::cast_slice(&indices), "shared math: water indices");
    let inputs = upload(bytemuck::cast_slice(&gpu_cases), "shared math: cases");
    let results = host(
        n * size_of::<GpuResult>(),
        storage,
        MemoryLocation::GpuToCpu,
        "shared math: results",
    );

    // Set 0 as common.glsl declares it, up to the last binding the functions read;
    // set 1 the test's own.
    use caustics::gpu_shared::binding;
    assert_eq!(
        (
            binding::FRAME,
            binding::OBJECTS,
            binding::WATER_VERTICES,
            binding::WATER_INDICES
        ),
        (0, 1, 2, 3),
        "set 0's layout below follows these numbers"
    );
    let frame_bindings = [
        (vk::DescriptorType::UNIFORM_BUFFER, 1),
        (vk::DescriptorType::UNIFORM_BUFFER, 1),
        (vk::DescriptorType::STORAGE_BUFFER, 1),
        (vk::DescriptorType::STORAGE_BUFFER, 1),
    ];
    let test_bindings = [
        (vk::DescriptorType::STORAGE_BUFFER, 1),
        (vk::DescriptorType::STORAGE_BUFFER, 1),
        (vk::DescriptorType::STORAGE_BUFFER, 1),
    ];
    let frame_layout = ctx
        .create_descriptor_set_layout(&frame_bindings, "shared math: set 0")
        .expect("layout");
    let test_layout = ctx
        .create_descriptor_set_layout(&test_bindings, "shared math: set 1")
        .expect("layout");
    let (frame_pool, frame_sets) = ctx
        .create_descriptor_sets(
            frame_layout,
            &frame_bindings,
            sets.len() as u32,
            "shared math: frames",
        )
        .expect("sets");
    let (test_pool, test_sets) = ctx
        .create_descriptor_sets(test_layout, &test_bindings, 1, "shared math: cases")
        .expect("sets");
    for (set, uniform) in frame_sets.iter().zip(&uniforms) {
        ctx.write_descriptors(
            *set,
            &[
                DescriptorWrite::Uniform(binding::FRAME, uniform),
                DescriptorWrite::Uniform(binding::OBJECTS, &frame_objects),
                DescriptorWrite::Storage(binding::WATER_VERTICES, &vertices),
                DescriptorWrite::Storage(binding::WATER_INDICES, &indices),
            ],
        );
    }
    ctx.write_descriptors(
        test_sets[0],
        &[
            DescriptorWrite::Storage(0, &inputs),
            DescriptorWrite::Storage(1, &results),
            DescriptorWrite::Storage(2, &objects),
        ],
    );
    let layout = ctx
        .create_pipeline_layout(&[frame_layout, test_layout], 16, "shared math")
        .expect("pipeline layout");
    let pipeline = ctx
        .create_compute_pipeline(&code, layout, "shared math")
        .expect("pipeline");

    // Cases come sorted by group: each group is one range.
    ctx.submit_and_wait(|cmd| {
        let rec = Recorder::new(&ctx, cmd);
        let mut first = 0u32;
        for (g, frame_set) in frame_sets.iter().enumerate() {
            let count = cases.iter().filter(|c| c.group == g).count() as u32;
            if count > 0 {
                rec.bind_compute_pipeline(pipeline, layout, &[*frame_set, test_sets[0]]);
                rec.push_constants(layout, &[first, count, 0u32, 0u32]);
                rec.dispatch(count.div_ceil(LOCAL_SIZE), 1);
            }
            first += count;
        }
        rec.memory_barrier(
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::AccessFlags::SHADER_WRITE,
            vk::PipelineStageFlags::HOST,
            vk::AccessFlags::HOST_READ,
        );
        Ok(())
    })
    .expect("the dispatch runs");
    let bytes = results.mapped_ref().expect("host-visible results");
    let out: Vec<GpuResult> = bytemuck::pod_collect_to_vec(&bytes[..n * size_of::<GpuResult>()]);

    ctx.destroy_pipeline(pipeline);
    ctx.destroy_pipeline_layout(layout);
    ctx.destroy_descriptor_pool(test_pool);
    ctx.destroy_descriptor_pool(frame_pool);
    ctx.destroy_descriptor_set_layout(test_layout);
    ctx.destroy_descriptor_set_layout(frame_layout);
    for b in [results, inputs, indices, vertices, objects, frame_objects]
        .into_iter()
        .chain(uniforms)
    {
        ctx.destroy_buffer(b);
    }
    common::assert_no_validation_errors(&ctx);
    out
}

#[test]
fn shared_glsl_functions_match_optics() {
    let sets = settings();
    let mut cases = table(&sets);
    for c in &cases {
        if let Some(why) = c.ill_conditioned(&sets[c.group]) {
            panic!("table case \"{}\" is ill-conditioned: {why}", c.name);
        }
    }
    let hand_picked = cases.len();
    cases.extend(random_cases(&sets, &mut Rng(0x5eed_ca57), RANDOM_CASES));
    cases.sort_by_key(|c| c.group);
    let results = run_on_gpu(&sets, &cases);

    let mut check = Checker::default();
    for (c, r) in cases.iter().zip(&results) {
        compare(&mut check, c, &sets[c.group], r);
    }
    println!(
        "{} cases ({hand_picked} hand-picked), {} comparisons; worst error {:.2e} of its scale ({})",
        cases.len(),
        check.compared,
        check.worst,
        check.worst_at
    );
    for (branch, count) in &check.branches {
        println!("  {branch}: {count}");
    }
    for name in check.failed_cases.iter().take(3) {
        let c = cases.iter().find(|c| &c.name == name).expect("a case");
        println!("failed case: {c:#?}");
    }
    assert!(
        check.failures.is_empty(),
        "{} of {} comparisons differ:\n{}",
        check.failures.len(),
        check.compared,
        check.failures.join("\n")
    );
}
