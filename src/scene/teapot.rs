//! The Utah teapot: parses Martin Newell's bicubic Bézier patch data and tessellates it
//! into a [`Mesh`], turned y up and standing on y = 0, in Newell's units (3.15 tall); the
//! caller scales it.

use std::str::FromStr;

use anyhow::{Context as _, anyhow, bail, ensure};
use glam::Vec3;

use super::mesh::Mesh;

/// Newell's patches and control points as shipped with the renderer (z up).
pub const NEWELL_TEAPOT: &str = include_str!("../../assets/newell-teapot.txt");

/// Grid side of the coarse copy used only to decide which way each patch faces.
const PROBE_TESSELLATION: u32 = 4;

/// 4x4 control points, row-major: the column index runs along `u`, the row along `v`.
type Patch = [Vec3; 16];

/// The embedded teapot with `tessellation` quads along each patch side.
///
/// # Panics
/// If `tessellation` is 0.
pub fn default_teapot(tessellation: u32) -> Mesh {
    tessellate(NEWELL_TEAPOT, tessellation)
        .expect("the embedded teapot data is valid, so only a tessellation of 0 can fail")
}

/// Parses patch data laid out like `assets/newell-teapot.txt` and evaluates every patch
/// on a `(tessellation + 1)^2` grid. Triangles are counter-clockwise seen from outside
/// and normals point outward, whichever way the file orients each patch.
pub fn tessellate(source: &str, tessellation: u32) -> anyhow::Result<Mesh> {
    ensure!(
        tessellation >= 1,
        "teapot tessellation must be at least 1, got 0"
    );
    let patches = parse(source)?;
    let side = u64::from(tessellation) + 1;
    ensure!(
        side * side * patches.len() as u64 <= u64::from(u32::MAX),
        "teapot tessellation {tessellation} needs more vertices than 32-bit indices reach"
    );
    let probes: Vec<Mesh> = patches
        .iter()
        .map(|p| patch_mesh(p, PROBE_TESSELLATION))
        .collect();
    let mut mesh = Mesh::default();
    for (patch, outward) in patches.iter().zip(faces_outward(&probes)) {
        let mut part = patch_mesh(patch, tessellation);
        if !outward {
            flip(&mut part);
        }
        mesh.append(&part);
    }
    Ok(mesh)
}

/// Reads `patches N`, N lines of 16 point indices, `points M`, M lines of `x y z`, with
/// blank lines and `#` comments anywhere, and turns z up into y up.
fn parse(source: &str) -> anyhow::Result<Vec<Patch>> {
    let last = source.lines().count();
    let mut lines = source
        .lines()
        .enumerate()
        .map(|(i, line)| (i + 1, line.trim()))
        .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'));
    let mut next = |what: &str| {
        lines.next().ok_or_else(|| {
            anyhow!("teapot data truncated: the file ends at line {last} before {what}")
        })
    };

    let patch_count = count(next("the `patches` line")?, "patches")?;
    let mut patch_lines = Vec::new();
    for k in 1..=patch_count {
        let (n, line) = next(&format!("patch {k} of {patch_count}"))?;
        let indices: [usize; 16] = numbers(n, line, "control-point indices")?;
        patch_lines.push((n, indices));
    }
    let point_count = count(next("the `points` line")?, "points")?;
    let mut points = Vec::new();
    for k in 1..=point_count {
        let (n, line) = next(&format!("point {k} of {point_count}"))?;
        let [x, y, z]: [f32; 3] = numbers(n, line, "coordinates")?;
        ensure!(
            [x, y, z].iter().all(|c| c.is_finite()),
            "line {n}: coordinates must be finite, found `{line}`"
        );
        // A rotation about x, so orientations survive: (x, y, z) -> (x, z, -y).
        points.push(Vec3::new(x, z, -y));
    }
    if let Some((n, line)) = lines.next() {
        bail!("line {n}: unexpected `{line}` after the last point");
    }
    ensure!(patch_count > 0, "teapot data has no patches");

    patch_lines
        .into_iter()
        .map(|(n, indices)| {
            let mut patch = [Vec3::ZERO; 16];
            for (p, &i) in patch.iter_mut().zip(&indices) {
                *p = *points.get(i).ok_or_else(|| {
                    anyhow!("line {n}: control-point index {i} out of range ({point_count} points)")
                })?;
            }
            Ok(patch)
        })
        .collect()
}

/// The count of a `keyword COUNT` line.
fn count((n, line): (usize, &str), keyword: &str) -> anyhow::Result<usize> {
    match line.split_whitespace().collect::<Vec<_>>()[..] {
        [k, c] if k == keyword => c
            .parse()
            .with_context(|| format!("line {n}: `{c}` is not a count of {keyword}")),
        _ => bail!("line {n}: expected `{keyword} COUNT`, found `{line}`"),
    }
}

/// Exactly `N` whitespace-separated numbers.
fn numbers<T, const N: usize>(n: usize, line: &str, what: &str) -> anyhow::Result<[T; N]>
where
    T: FromStr,
    T::Err: std::error::Error + Send + Sync + 'static,
{
    let values = line
        .split_whitespace()
        .map(|f| {
            f.parse()
                .with_context(|| format!("line {n}: `{f}` is not a number"))
        })
        .collect::<anyhow::Result<Vec<T>>>()?;
    let found = values.len();
    values
        .try_into()
        .map_err(|_| anyhow!("line {n}: expected {N} {what}, found {found}"))
}

/// One patch on a grid, wound and shaded towards `du x dv` (not necessarily outward).
fn patch_mesh(patch: &Patch, tessellation: u32) -> Mesh {
    let row = tessellation + 1;
    let mut mesh = Mesh::default();
    for j in 0..row {
        for i in 0..row {
            // Division, not multiplication by a step, so that the last column is exactly 1.
            let (u, v) = (
                i as f32 / tessellation as f32,
                j as f32 / tessellation as f32,
            );
            mesh.positions.push(evaluate(patch, u, v).0);
            mesh.normals.push(normal(patch, u, v).unwrap_or(Vec3::ZERO));
        }
    }
    for j in 0..tessellation {
        for i in 0..tessellation {
            let a = j * row + i;
            // Both halves turn from +u towards +v, the sense of du x dv.
            for tri in [[a, a + 1, a + row + 1], [a, a + row + 1, a + row]] {
                let [p, q, r] = tri.map(|k| mesh.positions[k as usize]);
                // A row collapsed to a pole evaluates to exactly one point: zero area.
                if (q - p).cross(r - p) != Vec3::ZERO {
                    mesh.indices.extend(tri);
                }
            }
        }
    }
    if mesh.normals.contains(&Vec3::ZERO) {
        let mut faces = mesh.clone();
        faces.compute_normals();
        for (n, face) in mesh.normals.iter_mut().zip(faces.normals) {
            if *n == Vec3::ZERO {
                *n = face;
            }
        }
    }
    mesh
}

/// Unit `du x dv` at `(u, v)`, or, where a derivative vanishes (the poles of the lid and
/// the bottom), a little way towards the patch centre, which tends to the pole's normal.
fn normal(patch: &Patch, u: f32, v: f32) -> Option<Vec3> {
    [0.0, 1e-3, 1e-2, 1e-1].into_iter().find_map(|h| {
        let (_, du, dv) = evaluate(patch, u + (0.5 - u) * h, v + (0.5 - v) * h);
        let n = du.cross(dv);
        let sin2 = n.length_squared() / (du.length_squared() * dv.length_squared());
        (sin2 > 1e-12).then(|| n.try_normalize()).flatten()
    })
}

/// Point and partial derivatives `d/du`, `d/dv` of a bicubic Bézier patch.
fn evaluate(patch: &Patch, u: f32, v: f32) -> (Vec3, Vec3, Vec3) {
    let rows: [(Vec3, Vec3); 4] =
        std::array::from_fn(|r| cubic(std::array::from_fn(|c| patch[4 * r + c]), u));
    let (point, dv) = cubic(rows.map(|r| r.0), v);
    let (du, _) = cubic(rows.map(|r| r.1), v);
    (point, du, dv)
}

/// Point and derivative of a cubic Bézier curve, by de Casteljau: equal control points
/// give exactly that point and `t` of 0 or 1 exactly an end, so poles collapse exactly
/// and neighbouring patches meet without cracks.
fn cubic([p0, p1, p2, p3]: [Vec3; 4], t: f32) -> (Vec3, Vec3) {
    let lerp = |a: Vec3, b: Vec3| if t == 1.0 { b } else { a + (b - a) * t };
    let (a, b, c) = (lerp(p0, p1), lerp(p1, p2), lerp(p2, p3));
    let (d, e) = (lerp(a, b), lerp(b, c));
    (lerp(d, e), 3.0 * (e - d))
}

fn flip(mesh: &mut Mesh) {
    for tri in mesh.indices.chunks_exact_mut(3) {
        tri.swap(1, 2);
    }
    for n in &mut mesh.normals {
        *n = -*n;
    }
}

/// Whether each patch's `du x dv` side is its outside; Newell did not orient all patches
/// alike. Each patch votes with rays leaving its probe triangles along their normals: a
/// ray that starts outside crosses the surface, taken unoriented, an even number of
/// times. The teapot is not closed (the lid sits loose in the rim, handle and spout
/// pierce the body), so a single ray can be wrong, but not most of a patch's.
fn faces_outward(probes: &[Mesh]) -> Vec<bool> {
    let all: Vec<[Vec3; 3]> = probes.iter().flat_map(triangles).collect();
    probes
        .iter()
        .map(|probe| {
            let votes: i64 = triangles(probe)
                .map(|[a, b, c]| {
                    let origin = (a + b + c) / 3.0;
                    let dir = (b - a).cross(c - a).normalize_or_zero();
                    let crossings = all.iter().filter(|t| ray_hits(origin, dir, **t)).count();
                    if crossings % 2 == 0 { 1 } else { -1 }
                })
                .sum();
            votes >= 0
        })
        .collect()
}

fn triangles(mesh: &Mesh) -> impl Iterator<Item = [Vec3; 3]> + '_ {
    mesh.indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]].map(|i| mesh.positions[i as usize]))
}

/// Möller–Trumbore from either side, counting only hits beyond a small distance since
/// each ray starts on its own triangle.
fn ray_hits(origin: Vec3, dir: Vec3, [a, b, c]: [Vec3; 3]) -> bool {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return false;
    }
    let s = (origin - a) / det;
    let q = s.cross(e1);
    let (u, v) = (s.dot(p), dir.dot(q));
    u >= 0.0 && v >= 0.0 && u + v <= 1.0 && e2.dot(q) > 1e-4
}

#[cfg(test)]
mod tests {
    use std::collections::HashSet;
    use std::f64::consts::PI;

    use super::*;

    fn signed_volume(mesh: &Mesh) -> f64 {
        triangles(mesh)
            .map(|[a, b, c]| f64::from(a.dot(b.cross(c))) / 6.0)
            .sum()
    }

    /// Solid angle of the mesh around `x` over 4 pi: 1 inside a closed outward mesh, 0
    /// outside.
    fn winding_number(mesh: &Mesh, x: Vec3) -> f64 {
        let total: f64 = triangles(mesh)
            .map(|t| {
                let [a, b, c] = t.map(|p| (p - x).as_dvec3());
                let [la, lb, lc] = [a, b, c].map(|v| v.length());
                let det = a.dot(b.cross(c));
                let div = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
                2.0 * det.atan2(div)
            })
            .sum();
        total / (4.0 * PI)
    }

    /// The source with line `n` (1-based) replaced.
    fn with_line(n: usize, text: &str) -> String {
        let mut lines: Vec<&str> = NEWELL_TEAPOT.lines().collect();
        lines[n - 1] = text;
        lines.join("\n")
    }

    fn error(source: &str) -> String {
        format!(
            "{:#}",
            tessellate(source, 4).expect_err("malformed input must fail")
        )
    }

    #[test]
    fn volume_converges_to_the_outline_of_revolution() {
        let coarse = signed_volume(&default_teapot(8));
        let fine = signed_volume(&default_teapot(32));
        assert!(coarse > 0.0 && fine > 0.0);
        assert!(
            (coarse - fine).abs() < 0.01 * fine,
            "{coarse} at 8 vs {fine} at 32"
        );

        // Independently of any mesh: revolve the outline in the x-y plane (column 0 of
        // the lid, rim, body and bottom patches) about the axis, V = -sum pi r^2 dy along
        // it from the knob's top to the bottom's centre, the bottom patch run backwards.
        let patches = parse(NEWELL_TEAPOT).unwrap();
        let mut revolved = 0.0;
        for k in [20, 24, 0, 4, 8, 28] {
            let backwards = k == 28;
            let column: [Vec3; 4] = std::array::from_fn(|r| patches[k][4 * r]);
            let at = |s: u32| {
                let t = s as f32 / 1000.0;
                cubic(column, if backwards { 1.0 - t } else { t })
                    .0
                    .as_dvec3()
            };
            for s in 0..1000 {
                let (a, b) = (at(s), at(s + 1));
                revolved -= PI * 0.5 * (a.x * a.x + b.x * b.x) * (b.y - a.y);
            }
        }
        // The lid (radius 1.3) sits loose in the rim (radius 1.4) at y = 2.4; the signed
        // volume closes that annulus with a cone to the origin instead of flat.
        let annulus_cone = PI * (1.4f64.powi(2) - 1.3f64.powi(2)) * 2.4 / 3.0;
        let body = revolved - annulus_cone;
        // Handle and spout add their tubes outside the body, about 1.4 together.
        assert!(
            (body..body + 2.0).contains(&fine),
            "volume {fine}, body of revolution {body}"
        );
        // Guards the reference itself (it comes to 24.46).
        assert!((24.0..25.0).contains(&body), "body of revolution {body}");
    }

    #[test]
    fn stands_on_the_ground_and_is_finite() {
        for tessellation in [1, 3, 8] {
            let mesh = default_teapot(tessellation);
            assert!(mesh.positions.iter().all(|p| p.is_finite()));
            assert!(
                mesh.normals
                    .iter()
                    .all(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-4)
            );
            assert_eq!(mesh.normals.len(), mesh.positions.len());
            let bounds = mesh.bounds().unwrap();
            assert!(bounds.min.y.abs() < 1e-5, "bottom at {}", bounds.min.y);
            assert!(
                (bounds.max.y - 3.15).abs() < 1e-4,
                "top at {}",
                bounds.max.y
            );
        }
    }

    #[test]
    fn normals_agree_with_faces_and_no_face_is_degenerate() {
        // Vertices are per patch, so no normal is shared across a crease; below 8 the
        // grid cannot follow the spout's lip.
        for tessellation in [8, 32] {
            let mesh = default_teapot(tessellation);
            for tri in mesh.indices.chunks_exact(3) {
                let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| mesh.positions[i as usize]);
                let face = (b - a).cross(c - a);
                assert!(face.length() > 0.0);
                for &i in tri {
                    let n = mesh.normals[i as usize];
                    assert!(
                        n.dot(face.normalize()) > 0.0,
                        "normal {n} at {}",
                        mesh.positions[i as usize]
                    );
                }
            }
        }
    }

    #[test]
    fn poles_have_the_analytic_normal() {
        // du vanishes at the knob's top and the bottom's centre; the limit is vertical,
        // which the neighbouring faces only approximate.
        let mesh = default_teapot(4);
        for (pole, up) in [
            (Vec3::new(0.0, 3.15, 0.0), Vec3::Y),
            (Vec3::ZERO, Vec3::NEG_Y),
        ] {
            let normals: Vec<Vec3> = (0..mesh.positions.len())
                .filter(|&i| mesh.positions[i].distance(pole) < 1e-6)
                .map(|i| mesh.normals[i])
                .collect();
            assert!(!normals.is_empty());
            for n in normals {
                assert!(n.dot(up) > 0.99999, "normal {n} at the pole {pole}");
            }
        }
    }

    #[test]
    fn faces_point_outward() {
        let mesh = default_teapot(16);
        let patches = parse(NEWELL_TEAPOT).unwrap();
        // Opposite sides of a tube's cross-section, halfway along it.
        let inside_tube = |a: usize, b: usize| {
            0.5 * (evaluate(&patches[a], 0.5, 0.5).0 + evaluate(&patches[b], 0.5, 0.5).0)
        };
        let inside = [
            Vec3::new(0.0, 1.2, 0.0),
            Vec3::new(0.0, 3.0, 0.0), // in the knob
            inside_tube(12, 13),      // handle
            inside_tube(16, 17),      // spout
        ];
        for x in inside {
            let w = winding_number(&mesh, x);
            assert!(w > 0.9, "winding number {w} inside at {x}");
        }
        for x in [
            Vec3::new(0.0, 4.0, 0.0),
            Vec3::new(0.0, 1.0, 2.5),
            Vec3::new(-2.2, 1.5, 0.0),
        ] {
            let w = winding_number(&mesh, x);
            assert!(w.abs() < 0.05, "winding number {w} outside at {x}");
        }
    }

    #[test]
    fn shared_edges_run_opposite_ways() {
        // Welded by position, a consistently oriented surface uses each directed edge once.
        let mesh = default_teapot(8);
        let key = |i: u32| {
            (mesh.positions[i as usize] * 1e4)
                .round()
                .as_ivec3()
                .to_array()
        };
        let mut edges = HashSet::new();
        for tri in mesh.indices.chunks_exact(3) {
            for (a, b) in [(tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])] {
                assert!(
                    edges.insert((key(a), key(b))),
                    "edge {} -> {} twice",
                    mesh.positions[a as usize],
                    mesh.positions[b as usize]
                );
            }
        }
    }

    #[test]
    fn patches_given_the_other_way_round_come_out_the_same() {
        // Mirroring u in every patch of the handle, lid and bottom turns their du x dv inward.
        let mirrored: Vec<String> = NEWELL_TEAPOT
            .lines()
            .enumerate()
            .map(|(i, line)| {
                let patch = i.wrapping_sub(5); // patch lines are lines 6 to 37
                if (12..16).contains(&patch) || (20..32).contains(&patch) {
                    let f: Vec<&str> = line.split_whitespace().collect();
                    let f: Vec<&str> = (0..16).map(|k| f[k / 4 * 4 + 3 - k % 4]).collect();
                    f.join(" ")
                } else {
                    line.to_owned()
                }
            })
            .collect();
        let original = default_teapot(16);
        let mirrored = tessellate(&mirrored.join("\n"), 16).unwrap();
        let (a, b) = (signed_volume(&original), signed_volume(&mirrored));
        assert!((a - b).abs() < 1e-3 * a, "volume {a} vs {b} mirrored");
        let inside = Vec3::new(0.0, 3.0, 0.0);
        assert!(winding_number(&mirrored, inside) > 0.9);
    }

    #[test]
    fn malformed_input_names_the_line() {
        let truncated: String = NEWELL_TEAPOT
            .lines()
            .take(100)
            .collect::<Vec<_>>()
            .join("\n");
        for (source, line) in [
            (truncated, "line 100"),
            (
                with_line(10, "999 13 14 15 48 49 50 51 52 53 54 55 56 57 58 59"),
                "line 10",
            ),
            (
                with_line(7, "3 16 17 18 7 19 20 21 11 22 23 24 15 25 26"),
                "line 7",
            ),
            (with_line(40, "1.4 abc 2.4"), "line 40"),
            (with_line(40, "1.4 NaN 2.4"), "line 40"),
            (with_line(38, "points many"), "line 38"),
            (with_line(5, "patches 31"), "line 37"),
            (format!("{NEWELL_TEAPOT}1 2 3"), "line 329"),
        ] {
            let message = error(&source);
            assert!(message.contains(line), "`{message}` does not name {line}");
        }
        for source in ["", "patches", "patches -1", "patches 1\n0 1", "points 3"] {
            error(source);
        }
        assert!(tessellate(NEWELL_TEAPOT, 0).is_err());
    }
}
