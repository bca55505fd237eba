//! Property tests of the loaders: scene TOML (`Scene::from_toml`) and Wavefront OBJ
//! (`Mesh::load_obj`) fed generated and mutated text. Whatever the text, loading never
//! panics; an error is one line (naming the file); and what loads is finite and
//! consistent (every index in range, every vertex, normal and matrix finite).
//!
//! Mutations start from `assets/default.toml` (and from generated OBJ files): lines
//! deleted, duplicated or swapped, numbers replaced by `nan`, `inf`, `-1`, `0`, `1e30`..,
//! bytes deleted, inserted or replaced, the text truncated. Case counts keep the file
//! well under 20 s in release on two cores (about 6 s).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use caustics::scene::{DEFAULT_SCENE, Mesh, Scene};
use proptest::prelude::*;
use proptest::sample::{Index, select};

/// What a number in the text may become.
const SPECIAL: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "-1",
    "0",
    "0.0",
    "-0.0",
    "1",
    "1e30",
    "-1e30",
    "1e-30",
    "3",
    "65",
    "180",
    "1e6",
    "4294967296",
    "-4294967297",
];

#[derive(Clone, Debug)]
enum Mutation {
    DeleteLine(Index),
    DuplicateLine(Index),
    SwapLines(Index, Index),
    ReplaceNumber(Index, String),
    DeleteByte(Index),
    InsertByte(Index, u8),
    ReplaceByte(Index, u8),
    Truncate(Index),
}

/// A byte a mutation inserts: mostly TOML's and OBJ's syntax, sometimes anything.
fn byte() -> impl Strategy<Value = u8> {
    prop_oneof![
        3 => select(b"[]{}=,.\"'#\n -+/0123456789eanfv".to_vec()),
        1 => any::<u8>(),
    ]
}

fn replacement() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => select(SPECIAL).prop_map(String::from),
        1 => (-1e3f64..1e3).prop_map(|x| format!("{x:?}")),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<Index>(), replacement()).prop_map(|(i, v)| Mutation::ReplaceNumber(i, v)),
        2 => any::<Index>().prop_map(Mutation::DeleteLine),
        1 => any::<Index>().prop_map(Mutation::DuplicateLine),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        1 => any::<Index>().prop_map(Mutation::DeleteByte),
        1 => (any::<Index>(), byte()).prop_map(|(i, b)| Mutation::InsertByte(i, b)),
        1 => (any::<Index>(), byte()).prop_map(|(i, b)| Mutation::ReplaceByte(i, b)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
    ]
}

/// Byte ranges of the numbers in `text`: a digit not inside a word, with the sign
/// before it and the digits, dots, exponents and underscores after it.
fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let word = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        if text[i].is_ascii_digit() && (i == 0 || !word(text[i - 1])) {
            let start = if i > 0 && matches!(text[i - 1], b'-' | b'+') {
                i - 1
            } else {
                i
            };
            let mut end = i;
            while end < text.len()
                && (text[end].is_ascii_digit()
                    || matches!(text[end], b'.' | b'e' | b'E' | b'_')
                    || (matches!(text[end], b'-' | b'+') && matches!(text[end - 1], b'e' | b'E')))
            {
                end += 1;
            }
            spans.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    spans
}

fn apply(text: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut text = text.to_vec();
    for m in mutations {
        let mut lines: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
        match m {
            Mutation::DeleteLine(i) => {
                lines.remove(i.index(lines.len()));
                text = lines.join(&b'\n');
            }
            Mutation::DuplicateLine(i) => {
                let i = i.index(lines.len());
                lines.insert(i, lines[i].clone());
                text = lines.join(&b'\n');
            }
            Mutation::SwapLines(a, b) => {
                let n = lines.len();
                lines.swap(a.index(n), b.index(n));
                text = lines.join(&b'\n');
            }
            Mutation::ReplaceNumber(i, value) => {
                let spans = numbers(&text);
                if !spans.is_empty() {
                    let (start, end) = spans[i.index(spans.len())];
                    text.splice(start..end, value.bytes());
                }
            }
            Mutation::DeleteByte(i) if !text.is_empty() => {
                text.remove(i.index(text.len()));
            }
            Mutation::InsertByte(i, b) => {
                let at = i.index(text.len() + 1);
                text.insert(at, *b);
            }
            Mutation::ReplaceByte(i, b) if !text.is_empty() => {
                let at = i.index(text.len());
                text[at] = *b;
            }
            Mutation::Truncate(i) => {
                let at = i.index(text.len() + 1);
                text.truncate(at);
            }
            Mutation::DeleteByte(_) | Mutation::ReplaceByte(..) => {}
        }
    }
    text
}

/// A folder of its own for this test binary's files.
fn temp_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("loaders-fuzz");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        // Failures are reported with the case; nothing is written into the tree.
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Loads `text` as the scene `fuzz.toml` in `dir`; fails the case on a panic, on an
/// error of more than one line or that does not name the file, and on a scene that
/// loads with anything non-finite in it.
fn check_scene(text: &str, dir: &Path) -> Result<(), TestCaseError> {
    let loaded = catch_unwind(AssertUnwindSafe(|| {
        Scene::from_toml(text, dir, "fuzz.toml")
    }));
    let Ok(result) = loaded else {
        return Err(TestCaseError::fail(format!("panic on:\n{text}")));
    };
    match result {
        Err(e) => {
            let message = format!("{e:#}");
            prop_assert!(!message.contains('\n'), "multi-line error: {message}");
            prop_assert!(!message.trim().is_empty(), "empty error");
            prop_assert!(message.contains("fuzz.toml"), "file not named: {message}");
        }
        Ok(scene) => {
            let camera = scene.camera(64, 48);
            prop_assert!(camera.view.is_finite() && camera.proj.is_finite());
            prop_assert!(scene.light_dir().is_finite());
            for o in &scene.objects {
                check_mesh(&o.mesh)?;
            }
            for (x, z) in [(0.0, 0.0), (0.3, -0.7), (-1.9, 1.9)] {
                let (h, grad) = scene.surface.height(x, z, 1.0);
                prop_assert!(h.is_finite() && grad.is_finite(), "water at {x}, {z}");
            }
            prop_assert!(scene.surface.lowest().is_finite());
        }
    }
    Ok(())
}

fn check_mesh(mesh: &Mesh) -> Result<(), TestCaseError> {
    prop_assert_eq!(mesh.indices.len() % 3, 0);
    prop_assert_eq!(mesh.normals.len(), mesh.positions.len());
    prop_assert!(
        mesh.indices
            .iter()
            .all(|&i| (i as usize) < mesh.positions.len())
    );
    prop_assert!(mesh.positions.iter().all(|p| p.is_finite()));
    prop_assert!(mesh.normals.iter().all(|n| n.is_finite()));
    Ok(())
}

/// A number for a generated scene: mostly plausible, sometimes anything `SPECIAL`.
fn num(lo: f64, hi: f64) -> impl Strategy<Value = String> {
    prop_oneof![
        8 => (lo..hi).prop_map(|x| format!("{x:?}")),
        1 => select(SPECIAL).prop_map(String::from),
    ]
}

fn vector(n: usize, lo: f64, hi: f64) -> impl Strategy<Value = String> {
    prop::collection::vec(num(lo, hi), n).prop_map(|v| format!("[{}]", v.join(", ")))
}

/// `key = value`, or nothing (the default) now and then.
fn field(key: &'static str, value: impl Strategy<Value = String>) -> impl Strategy<Value = String> {
    prop::option::weighted(0.9, value).prop_map(move |v| match v {
        Some(v) => format!("{key} = {v}\n"),
        None => String::new(),
    })
}

fn wave() -> impl Strategy<Value = String> {
    (
        num(-0.05, 0.05),
        num(0.05, 2.0),
        vector(2, -1.0, 1.0),
        prop::option::of(num(0.0, 2.0)),
        field("phase", num(-7.0, 7.0)),
    )
        .prop_map(|(a, l, d, speed, phase)| {
            let speed = speed.map(|s| format!("speed = {s}\n")).unwrap_or_default();
            format!(
                "[[water.waves]]\namplitude = {a}\nwavelength = {l}\ndirection = {d}\n{speed}{phase}"
            )
        })
}

fn lens() -> impl Strategy<Value = String> {
    (vector(2, -1.0, 1.0), num(0.0, 1.0), num(0.0, 1.0))
        .prop_map(|(c, r, a)| format!("{{ center = {c}, radius = {r}, aperture = {a} }}"))
}

fn shape() -> impl Strategy<Value = String> {
    prop_oneof![
        (
            vector(2, 0.0, 6.0),
            num(0.0, 3.0),
            field("rim", num(-0.2, 0.5)),
            field("deck", num(-0.2, 1.0))
        )
            .prop_map(|(size, depth, rim, deck)| {
                format!("kind = \"pool\"\nsize = {size}\ndepth = {depth}\n{rim}{deck}")
            }),
        vector(2, 0.0, 6.0).prop_map(|size| format!("kind = \"plane\"\nsize = {size}\n")),
        select(&[0i64, 1, 2, 3, 65, -1][..])
            .prop_map(|t| format!("kind = \"teapot\"\ntessellation = {t}\n")),
    ]
}

fn object() -> impl Strategy<Value = String> {
    (
        select(&["pool", "teapot", "rock", "", " ", "pool"][..]),
        shape(),
        field("position", vector(3, -2.0, 2.0)),
        field("scale", num(0.0, 2.0)),
        field("rotate_y_deg", num(-360.0, 360.0)),
        vector(3, 0.0, 1.2),
        prop::option::of((num(0.0, 0.5), num(0.0, 0.05), vector(3, 0.0, 1.0))),
    )
        .prop_map(|(name, shape, position, scale, rotate, albedo, tiles)| {
            let tiles = tiles
                .map(|(s, w, g)| {
                    format!("tiles = {{ size = {s}, grout_width = {w}, grout = {g} }}\n")
                })
                .unwrap_or_default();
            format!(
                "[[objects]]\nname = \"{name}\"\n{position}{scale}{rotate}albedo = {albedo}\n{tiles}[objects.shape]\n{shape}"
            )
        })
}

/// A scene whose every table and field has the right shape, with generated numbers.
fn scene_text() -> impl Strategy<Value = String> {
    let camera = (
        vector(3, -4.0, 6.0),
        vector(3, -4.0, 4.0),
        field("fov_y_deg", num(-10.0, 190.0)),
    )
        .prop_map(|(eye, target, fov)| format!("[camera]\neye = {eye}\ntarget = {target}\n{fov}"));
    let light = (
        vector(3, -1.0, 0.2),
        field("irradiance", num(-0.5, 3.0)),
        field("ambient", num(-0.1, 0.5)),
        field("sky", vector(3, -0.1, 1.0)),
    )
        .prop_map(|(d, e, a, sky)| format!("[light]\ndirection = {d}\n{e}{a}{sky}"));
    let water = (
        vector(2, 0.0, 6.0),
        field("eta", num(0.8, 3.5)),
        field("absorption", num(-0.1, 1.0)),
        any::<bool>(),
        field("deep", vector(3, -0.1, 1.0)),
        prop::collection::vec(lens(), 0..3),
        prop::collection::vec(wave(), 0..4),
    )
        .prop_map(|(size, eta, k, fresnel, deep, lenses, waves)| {
            format!(
                "[water]\nsize = {size}\n{eta}{k}fresnel = {fresnel}\n{deep}lenses = [{}]\n{}",
                lenses.join(", "),
                waves.join("\n")
            )
        });
    (camera, light, water, prop::collection::vec(object(), 0..4)).prop_map(
        |(camera, light, water, objects)| {
            format!("{camera}\n{light}\n{water}\n{}", objects.join("\n"))
        },
    )
}

proptest! {
    #![proptest_config(config(800))]

    #[test]
    fn mutated_default_scenes_never_panic_and_fail_in_one_line(
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let text = apply(DEFAULT_SCENE.as_bytes(), &mutations);
        check_scene(&String::from_utf8_lossy(&text), &temp_dir())?;
    }

    #[test]
    fn generated_scenes_never_panic_and_load_only_finite_geometry(
        text in scene_text(),
        mutations in prop::collection::vec(mutation(), 0..2),
    ) {
        let text = apply(text.as_bytes(), &mutations);
        check_scene(&String::from_utf8_lossy(&text), &temp_dir())?;
    }
}

/// Files of the OBJ tests, one per case.
static OBJ_FILES: AtomicUsize = AtomicUsize::new(0);

/// Writes `text` to a file of its own and loads it; fails the case on a panic, on an
/// error of more than one line, and on a mesh that is not finite and consistent.
fn check_obj(text: &[u8]) -> Result<(), TestCaseError> {
    let n = OBJ_FILES.fetch_add(1, Ordering::Relaxed);
    let path = temp_dir().join(format!("case-{n}.obj"));
    std::fs::write(&path, text).unwrap();
    let loaded = catch_unwind(|| Mesh::load_obj(&path));
    let _ = std::fs::remove_file(&path);
    let Ok(result) = loaded else {
        return Err(TestCaseError::fail(format!(
            "panic on:\n{}",
            String::from_utf8_lossy(text)
        )));
    };
    match result {
        Err(e) => {
            let message = format!("{e:#}");
            prop_assert!(!message.contains('\n'), "multi-line error: {message}");
            prop_assert!(!message.trim().is_empty(), "empty error");
        }
        Ok(mesh) => {
            check_mesh(&mesh)?;
            prop_assert!(mesh.triangle_count() > 0);
        }
    }
    Ok(())
}

fn obj_num() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => (-2.0f64..2.0).prop_map(|x| format!("{x}")),
        1 => select(SPECIAL).prop_map(String::from),
        1 => select(&["1e39", "-1e39", "x", "", "1.2.3", "0x10"][..]).prop_map(String::from),
    ]
}

/// A face corner: `v`, `v/t`, `v//n` or `v/t/n`, indices absolute or relative (negative),
/// sometimes out of range or zero.
fn corner(vertices: usize) -> impl Strategy<Value = String> {
    let index = move || {
        let n = vertices as i64;
        prop_oneof![
            8 => 1..=n.max(1),
            1 => -n.max(1)..=-1,
            1 => select(vec![0i64, n + 1, -(n + 1), i64::MAX, i64::MIN, 4294967296]),
        ]
    };
    (
        index(),
        prop::option::of(index()),
        prop::option::of(index()),
    )
        .prop_map(|(v, t, n)| match (t, n) {
            (None, None) => format!("{v}"),
            (Some(t), None) => format!("{v}/{t}"),
            (None, Some(n)) => format!("{v}//{n}"),
            (Some(t), Some(n)) => format!("{v}/{t}/{n}"),
        })
}

fn obj_line(vertices: usize) -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::collection::vec(obj_num(), 3..=4).prop_map(|v| format!("v {}", v.join(" "))),
        2 => prop::collection::vec(obj_num(), 3).prop_map(|v| format!("vn {}", v.join(" "))),
        1 => prop::collection::vec(obj_num(), 2).prop_map(|v| format!("vt {}", v.join(" "))),
        4 => prop::collection::vec(corner(vertices), 1..6).prop_map(|c| format!("f {}", c.join(" "))),
        1 => select(&["o part", "g group", "s 1", "usemtl none", "mtllib missing.mtl", "# note", "", "l 1 2", "p 1"][..])
            .prop_map(String::from),
    ]
}

/// An OBJ file: a few vertices, then faces among them and other lines mixed in.
fn obj_text() -> impl Strategy<Value = String> {
    (1usize..12).prop_flat_map(|n| {
        (
            prop::collection::vec(prop::collection::vec(-2.0f64..2.0, 3), n),
            prop::collection::vec(obj_line(n), 0..16),
        )
            .prop_map(|(vertices, lines)| {
                let mut text: String = vertices
                    .iter()
                    .map(|v| format!("v {} {} {}\n", v[0], v[1], v[2]))
                    .collect();
                for l in lines {
                    text.push_str(&l);
                    text.push('\n');
                }
                text
            })
    })
}

proptest! {
    #![proptest_config(config(800))]

    #[test]
    fn generated_obj_files_never_panic_and_load_consistent_meshes(
        text in obj_text(),
        mutations in prop::collection::vec(mutation(), 0..3),
    ) {
        check_obj(&apply(text.as_bytes(), &mutations))?;
    }

    #[test]
    fn mutated_obj_files_never_panic(
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let cube = "o cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                    vn 0 0 -1\nvn 0 0 1\nvt 0 0\nvt 1 1\n\
                    f 1//1 2//1 3//1 4//1\nf 5/1/2 6/2/2 7/1/2\nf 5 7 8\nf -1 -2 -3\n";
        check_obj(&apply(cube.as_bytes(), &mutations))?;
    }
}
