//! The Mitsuba 3 scene of `export --format mitsuba`: `scene.xml`, beside the OBJ files
//! `export` writes, holding the frame's water as a dielectric (with its absorption as
//! a medium inside it), every object as a diffuse surface, the sun, the renderer's
//! ambient term and the camera, from the same values `frame.json` holds.
//! `tools/render_mitsuba.py` renders it.

use std::fmt::Write as _;

/// One frame, as Mitsuba needs it (world space, metres, y up).
pub struct Frame<'a> {
    pub time: f32,
    /// Film width and height, pixels.
    pub size: [u32; 2],
    pub eye: [f32; 3],
    pub target: [f32; 3],
    pub up: [f32; 3],
    pub fov_y_deg: f32,
    /// The camera's near and far planes, metres.
    pub clip: [f32; 2],
    /// The direction sunlight travels, unit length.
    pub light_direction: [f32; 3],
    /// `E0`: irradiance on a plane perpendicular to the light.
    pub irradiance: f32,
    /// The renderer's ambient `I_a` relative to `E0`.
    pub ambient: f32,
    pub eta: f32,
    /// `K` of red, green and blue, 1/m.
    pub absorption: [f32; 3],
    pub fresnel: bool,
    /// The water's OBJ file, relative to `scene.xml`.
    pub water_obj: &'a str,
    pub objects: Vec<Object<'a>>,
}

pub struct Object<'a> {
    /// The object's file stem: unique in the scene, letters, digits, `-` and `_`.
    pub stem: &'a str,
    /// Its OBJ file, relative to `scene.xml`.
    pub obj: &'a str,
    pub albedo: [f32; 3],
    /// Whether the renderer draws grout lines on it (not exported).
    pub tiled: bool,
}

/// Mitsuba's id of the water's medium.
pub const WATER_MEDIUM: &str = "water-medium";

/// Samples per pixel and longest path of the scene's defaults (`$spp`, `$max_depth`),
/// which `mitsuba -D` or `mi.load_file(..., spp=N)` override.
pub const DEFAULT_SPP: u32 = 1024;
pub const DEFAULT_MAX_DEPTH: u32 = 12;

/// The text of `scene.xml`.
pub fn scene_xml(f: &Frame<'_>) -> String {
    let mut x = Xml::default();
    x.line(r#"<?xml version="1.0" encoding="utf-8"?>"#);
    x.comment(&format!(
        "The caustics renderer's frame at t = {} s as a Mitsuba 3 scene: world space, \
         metres, y up. Rendered by tools/render_mitsuba.py.",
        f.time
    ));
    x.open("scene", &[("version", "3.0.0")]);
    x.leaf(
        "default",
        &[("name", "spp"), ("value", &DEFAULT_SPP.to_string())],
    );
    x.leaf(
        "default",
        &[
            ("name", "max_depth"),
            ("value", &DEFAULT_MAX_DEPTH.to_string()),
        ],
    );
    x.comment(
        "volpath: a path tracer that also follows the absorbing water (path ignores \
         media, ptracer has none). The caustics seen through the water are paths sun, \
         water surface, diffuse surface, water surface, eye: with a directional (delta) \
         sun and a pinhole camera no integrator of Mitsuba 3 samples them, since a shadow \
         ray towards the sun (path, volpath) or towards the camera (ptracer) cannot pass \
         the refracting surface and a sampled direction never meets a delta light. Here \
         the sun lights what it reaches directly, and the ambient sky everything. \
         tools/render_mitsuba.py replaces the sun by a distant disc of the same \
         irradiance (its angular radius an option of the script, 1 degree by default), \
         which sampled directions meet through the water: that renders the caustics, \
         blurred by the disc's size.",
    );
    x.open("integrator", &[("type", "volpath")]);
    x.leaf("integer", &[("name", "max_depth"), ("value", "$max_depth")]);
    x.close("integrator");

    x.comment("The camera: vertical field of view, the renderer's near and far planes.");
    x.open("sensor", &[("type", "perspective")]);
    x.leaf("string", &[("name", "fov_axis"), ("value", "y")]);
    x.float("fov", f.fov_y_deg);
    x.float("near_clip", f.clip[0]);
    x.float("far_clip", f.clip[1]);
    x.open("transform", &[("name", "to_world")]);
    x.leaf(
        "lookat",
        &[
            ("origin", &triple(f.eye)),
            ("target", &triple(f.target)),
            ("up", &triple(f.up)),
        ],
    );
    x.close("transform");
    x.open("sampler", &[("type", "independent")]);
    x.leaf("integer", &[("name", "sample_count"), ("value", "$spp")]);
    x.close("sampler");
    x.open("film", &[("type", "hdrfilm")]);
    x.integer("width", f.size[0]);
    x.integer("height", f.size[1]);
    x.leaf("string", &[("name", "pixel_format"), ("value", "rgb")]);
    x.close("film");
    x.close("sensor");

    x.comment(
        "The sun: E0, irradiance on a plane perpendicular to the light, along the \
         direction the light travels.",
    );
    x.open("emitter", &[("type", "directional"), ("id", "sun")]);
    x.leaf(
        "vector",
        &[("name", "direction"), ("value", &triple(f.light_direction))],
    );
    x.rgb("irradiance", [f.irradiance; 3]);
    x.close("emitter");
    x.comment(
        "The renderer's ambient term I_a = albedo * ambient * E0 as a uniform sky of \
         radiance ambient * E0 / pi: a diffuse surface open to all of it receives \
         irradiance ambient * E0.",
    );
    x.open("emitter", &[("type", "constant"), ("id", "ambient")]);
    x.rgb(
        "radiance",
        [f.ambient * f.irradiance / std::f32::consts::PI; 3],
    );
    x.close("emitter");

    let absorbing = f.absorption.iter().any(|k| *k > 0.0);
    if absorbing {
        x.comment(
            "The water's absorption K of red, green and blue (1/m, the paper's e^(-K s)): \
             extinction K, no scattering.",
        );
        x.open("medium", &[("type", "homogeneous"), ("id", WATER_MEDIUM)]);
        x.rgb("sigma_t", f.absorption);
        x.rgb("albedo", [0.0; 3]);
        x.close("medium");
    }
    x.comment(&format!(
        "The water surface at t = {} s: air (index 1) above, the side its normals face; \
         water below.{}",
        f.time,
        if f.fresnel {
            ""
        } else {
            " The renderer draws this frame without Fresnel terms; a dielectric always has them."
        }
    ));
    x.open("shape", &[("type", "obj"), ("id", "water")]);
    x.leaf("string", &[("name", "filename"), ("value", f.water_obj)]);
    x.open("bsdf", &[("type", "dielectric")]);
    x.float("int_ior", f.eta);
    x.float("ext_ior", 1.0);
    x.close("bsdf");
    if absorbing {
        x.leaf("ref", &[("name", "interior"), ("id", WATER_MEDIUM)]);
    }
    x.close("shape");

    if f.objects.iter().any(|o| o.tiled) {
        x.comment("Grout lines are not exported: a tiled object is its albedo alone.");
    }
    x.comment(
        "Objects: diffuse with their albedo, two-sided, so that a face seen from its back \
         (through the teapot's open seams) is not black.",
    );
    for o in &f.objects {
        x.open(
            "shape",
            &[("type", "obj"), ("id", &format!("object-{}", o.stem))],
        );
        x.leaf("string", &[("name", "filename"), ("value", o.obj)]);
        x.open("bsdf", &[("type", "twosided")]);
        x.open("bsdf", &[("type", "diffuse")]);
        x.rgb("reflectance", o.albedo);
        x.close("bsdf");
        x.close("bsdf");
        x.close("shape");
    }
    x.close("scene");
    x.out
}

/// `x, y, z` with each number as it round-trips.
fn triple(v: [f32; 3]) -> String {
    format!("{}, {}, {}", v[0], v[1], v[2])
}

/// A small indenting XML writer: attribute values escaped, comments kept legal.
#[derive(Default)]
struct Xml {
    out: String,
    depth: usize,
}

impl Xml {
    fn line(&mut self, text: &str) {
        for _ in 0..self.depth {
            self.out.push_str("    ");
        }
        self.out.push_str(text);
        self.out.push('\n');
    }

    fn tag(name: &str, attrs: &[(&str, &str)], end: &str) -> String {
        let mut t = format!("<{name}");
        for (k, v) in attrs {
            let _ = write!(t, " {k}=\"{}\"", escape(v));
        }
        t + end
    }

    fn open(&mut self, name: &str, attrs: &[(&str, &str)]) {
        self.line(&Self::tag(name, attrs, ">"));
        self.depth += 1;
    }

    fn close(&mut self, name: &str) {
        self.depth -= 1;
        self.line(&format!("</{name}>"));
    }

    fn leaf(&mut self, name: &str, attrs: &[(&str, &str)]) {
        self.line(&Self::tag(name, attrs, "/>"));
    }

    fn float(&mut self, name: &str, value: f32) {
        self.leaf("float", &[("name", name), ("value", &value.to_string())]);
    }

    fn integer(&mut self, name: &str, value: u32) {
        self.leaf("integer", &[("name", name), ("value", &value.to_string())]);
    }

    fn rgb(&mut self, name: &str, value: [f32; 3]) {
        self.leaf("rgb", &[("name", name), ("value", &triple(value))]);
    }

    /// A comment, wrapped; `--` (not allowed in a comment) becomes `- -`.
    fn comment(&mut self, text: &str) {
        let text = text.replace("--", "- -");
        let mut lines = vec![String::new()];
        for word in text.split_whitespace() {
            let last = lines.last_mut().expect("one line at least");
            if !last.is_empty() && last.len() + word.len() + 1 > 84 {
                lines.push(word.to_string());
            } else {
                if !last.is_empty() {
                    last.push(' ');
                }
                last.push_str(word);
            }
        }
        if lines.len() == 1 {
            self.line(&format!("<!-- {} -->", lines[0]));
            return;
        }
        self.line("<!--");
        for l in &lines {
            self.line(&format!("    {l}"));
        }
        self.line("-->");
    }
}

/// `text` as an attribute value.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_are_escaped_and_comments_stay_legal() {
        assert_eq!(escape(r#"a&b<c>"d'"#), "a&amp;b&lt;c&gt;&quot;d&apos;");
        let mut x = Xml::default();
        x.comment("one -- two");
        assert_eq!(x.out, "<!-- one - - two -->\n");
        x.open("a", &[("v", "x\"y")]);
        x.close("a");
        assert!(x.out.ends_with("<a v=\"x&quot;y\">\n</a>\n"), "{}", x.out);
    }
}
