//! The profiling harness end to end at tiny sizes: results files parse with their
//! documented fields, every pass is timed, timestamps are positive and nest inside the
//! frame, and the charts are written; `--no-shadows` skips the light visibility pass;
//! fitted planes (`-n auto`) are points of their own, one per tolerance.

use std::path::Path;
use std::process::Command;

const PASSES: [&str; 5] = [
    "object textures",
    "light visibility",
    "caustic map",
    "reflection",
    "camera pass",
];

/// Runs `caustics bench ARGS --out DIR` and returns its stdout, failing on a non-zero
/// exit with both streams.
fn run_bench(dir: &Path, args: &[&str]) -> String {
    let _ = std::fs::remove_dir_all(dir);
    let out = Command::new(env!("CARGO_BIN_EXE_caustics"))
        .arg("bench")
        .args(args)
        .arg("--out")
        .arg(dir)
        .output()
        .expect("the binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// `bench.csv` of a run: its header and its rows.
struct Csv {
    headers: csv::StringRecord,
    rows: Vec<csv::StringRecord>,
}

impl Csv {
    fn read(dir: &Path) -> Csv {
        let mut csv = csv::Reader::from_path(dir.join("bench.csv")).unwrap();
        let headers = csv.headers().unwrap().clone();
        let rows = csv.records().map(Result::unwrap).collect();
        Csv { headers, rows }
    }

    /// Column `name` of row `row`.
    fn get(&self, row: usize, name: &str) -> &str {
        let i = self.headers.iter().position(|h| h == name);
        &self.rows[row][i.unwrap_or_else(|| panic!("bench.csv lacks {name}: {:?}", self.headers))]
    }

    fn number(&self, row: usize, name: &str) -> f64 {
        self.get(row, name)
            .parse()
            .unwrap_or_else(|e| panic!("{name} of row {row}: {e}"))
    }
}

#[test]
fn bench_writes_results_and_charts() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench");
    let stdout = run_bench(
        &dir,
        &[
            "--planes",
            "1,3",
            "--size",
            "48x32",
            "--texture-size",
            "32",
            "--water-grid",
            "8",
            "--warmup",
            "1",
            "--frames",
            "4",
            "--fine",
            "--validate",
        ],
    );
    assert!(
        stdout.contains("planes") && stdout.lines().count() >= 3,
        "summary table:\n{stdout}"
    );

    // CSV: one row per point, every documented column.
    let csv = Csv::read(&dir);
    let mut columns = vec![
        "device",
        "driver",
        "api_version",
        "slab_test",
        "fragment_subgroups",
        "planes",
        "width",
        "height",
        "texture_size",
    ];
    columns.extend([
        "water_grid",
        "objects",
        "shadows",
        "frames",
        "fps",
        "texture_bytes",
        "light_visibility_bytes",
        "reflection_bytes",
        "volumetric_bytes",
    ]);
    let stats: Vec<String> = [
        "object_textures",
        "light_visibility",
        "caustic_map",
        "reflection",
        "camera_pass",
        "gpu_frame",
        "cpu_frame",
    ]
    .iter()
    .flat_map(|p| ["median", "p5", "p95"].map(|s| format!("{p}_{s}_ms")))
    .collect();
    for c in columns
        .iter()
        .copied()
        .chain(stats.iter().map(String::as_str))
    {
        assert!(
            csv.headers.iter().any(|h| h == c),
            "bench.csv lacks {c}: {:?}",
            csv.headers
        );
    }
    assert_eq!(csv.rows.len(), 2);
    for row in 0..csv.rows.len() {
        let col = |name: &str| csv.number(row, name);
        assert_eq!(col("frames"), 4.0);
        assert!(col("fps") > 0.0);
        for s in &stats {
            assert!(col(s) > 0.0, "{s} must be positive");
        }
        assert!(col("gpu_frame_p5_ms") <= col("gpu_frame_median_ms"));
        assert!(col("gpu_frame_median_ms") <= col("gpu_frame_p95_ms"));
        assert!(col("texture_bytes") > 0.0);
        assert!(col("light_visibility_bytes") > 0.0);
        assert!(col("reflection_bytes") > 0.0);
        assert_eq!(csv.get(row, "shadows"), "true");
    }

    // JSON: per frame, every pass timed, positive, and inside the frame's own span.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bench.json")).unwrap()).unwrap();
    assert!(!json["device"]["device"].as_str().unwrap().is_empty());
    // Which camera pass ran: culled by subgroup, or visiting every object.
    assert!(json["device"]["fragment_subgroups"].is_boolean());
    for result in json["results"].as_array().unwrap() {
        assert_eq!(result["config"]["shadows"], true);
        assert!(result["light_visibility_bytes"].as_u64().unwrap() > 0);
        for p in PASSES {
            assert!(
                result["passes"][p]["median"].as_f64().unwrap() > 0.0,
                "{p} missing"
            );
        }
        let frames = result["per_frame"].as_array().unwrap();
        assert_eq!(frames.len(), 4);
        for f in frames {
            assert_eq!(f["passes_ms"].as_array().unwrap().len(), PASSES.len());
            let frame = f["gpu_frame_ms"].as_f64().unwrap();
            let passes: Vec<f64> = f["passes_ms"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert!(
                passes.iter().all(|p| *p > 0.0),
                "a pass took no time: {passes:?}"
            );
            let sum: f64 = passes.iter().sum();
            assert!(
                sum <= frame + 1e-3,
                "passes ({sum} ms) exceed the frame ({frame} ms)"
            );
        }
        // --fine times each object inside each pass (the object textures are kept from
        // the warm-up frames: only the water moves).
        let scopes = result["scopes"].as_object().unwrap();
        for scope in [
            "light visibility: water",
            "caustic map: teapot",
            "caustic map: beam lists",
            "camera pass: water surface",
        ] {
            assert!(scopes.contains_key(scope), "no fine timing for {scope}");
        }
    }

    for chart in ["fps", "passes", "memory"] {
        let png = image::open(dir.join(format!("{chart}.png"))).unwrap();
        assert_eq!((png.width(), png.height()), (900, 560));
        let svg = std::fs::read_to_string(dir.join(format!("{chart}.svg"))).unwrap();
        assert!(svg.contains("<svg"), "{chart}.svg");
    }
}

/// `--no-shadows`: every point is recorded without shadows, the light visibility pass
/// takes no time (it is not run), every other pass does, and its memory is still held.
#[test]
fn bench_without_shadows_skips_the_light_visibility_pass() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-no-shadows");
    run_bench(
        &dir,
        &[
            "--no-shadows",
            "--planes",
            "2",
            "--method",
            "planes,image-space",
            "--size",
            "48x32",
            "--texture-size",
            "32",
            "--water-grid",
            "8",
            "--warmup",
            "1",
            "--frames",
            "2",
        ],
    );
    let csv = Csv::read(&dir);
    assert_eq!(csv.rows.len(), 2);
    for row in 0..csv.rows.len() {
        assert_eq!(csv.get(row, "shadows"), "false");
        assert_eq!(csv.number(row, "light_visibility_median_ms"), 0.0);
        assert!(csv.number(row, "caustic_map_median_ms") > 0.0);
        assert!(csv.number(row, "light_visibility_bytes") > 0.0);
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bench.json")).unwrap()).unwrap();
    for result in json["results"].as_array().unwrap() {
        assert_eq!(result["config"]["shadows"], false);
        for f in result["per_frame"].as_array().unwrap() {
            let passes = f["passes_ms"].as_array().unwrap();
            assert_eq!(passes.len(), PASSES.len());
            for (p, ms) in PASSES.iter().zip(passes) {
                let ms = ms.as_f64().unwrap();
                assert_eq!(ms == 0.0, *p == "light visibility", "{p}: {ms} ms");
            }
        }
    }
}

/// `--floor`: every point is followed by the same point at its floor, flagged as such in
/// both results files, every pass of both timed, and stdout holds a line per point of
/// each pass's time against its floor.
#[test]
fn bench_floor_measures_each_point_again_at_its_floor() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-floor");
    let stdout = run_bench(
        &dir,
        &[
            "--floor",
            "--planes",
            "2,auto",
            "--method",
            "planes,image-space",
            "--size",
            "48x32",
            "--texture-size",
            "32",
            "--water-grid",
            "8",
            "--warmup",
            "1",
            "--frames",
            "2",
            "--validate",
        ],
    );
    let csv = Csv::read(&dir);
    // planes at 2 and auto, image-space at 2 and auto, each with its floor.
    assert_eq!(csv.rows.len(), 8);
    for point in (0..csv.rows.len()).step_by(2) {
        let floor = point + 1;
        assert_eq!(csv.get(point, "floor"), "false");
        assert_eq!(csv.get(floor, "floor"), "true");
        for name in ["method", "planes", "plane_tolerance", "width", "water_grid"] {
            assert_eq!(csv.get(point, name), csv.get(floor, name), "{name}");
        }
        for row in [point, floor] {
            for pass in ["caustic_map", "camera_pass"] {
                let ms = csv.number(row, &format!("{pass}_median_ms"));
                assert!(ms > 0.0, "{pass}: {ms} ms");
            }
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bench.json")).unwrap()).unwrap();
    let flags: Vec<bool> = json["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["config"]["floor"].as_bool().unwrap())
        .collect();
    assert_eq!(flags, [false, true].repeat(4));
    let table: Vec<&str> = stdout
        .lines()
        .skip_while(|l| !l.contains("against the floor"))
        .take_while(|l| !l.starts_with("wrote"))
        .collect();
    assert_eq!(table.len(), 5, "{stdout}");
    for line in &table[1..] {
        // Each pass and the frame: "time / floor = ratio".
        assert_eq!(line.matches(" / ").count(), PASSES.len() + 1, "{line}");
    }
}

/// `-n 1,auto --plane-tolerance 0.5,8`: one even point and one fitted point per
/// tolerance, validated. Every results file says `auto` with the tolerance and budget
/// (empty for the even point), and the planes each fitted point chose: at least one per
/// object, more at the finer tolerance; fitted points have no volumetric slices to
/// compare.
#[test]
fn bench_sweeps_fitted_planes_per_tolerance() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-fitted");
    let stdout = run_bench(
        &dir,
        &[
            "-n",
            "1,auto",
            "--plane-tolerance",
            "0.5,8",
            "--plane-budget",
            "300",
            "--size",
            "48x32",
            "--texture-size",
            "128",
            "--water-grid",
            "8",
            "--warmup",
            "1",
            "--frames",
            "2",
            "--validate",
        ],
    );
    let table: Vec<Vec<&str>> = stdout
        .lines()
        .map(|l| l.split_whitespace().collect())
        .filter(|w: &Vec<&str>| w.first() == Some(&"planes"))
        .collect();
    assert_eq!(table.len(), 3, "{stdout}");
    assert_eq!(&table[0][1..4], ["1", "-", "-"], "{stdout}");
    assert_eq!(&table[1][1..4], ["auto", "0.5", "300"], "{stdout}");
    assert_eq!(&table[2][1..4], ["auto", "8", "300"], "{stdout}");

    let csv = Csv::read(&dir);
    assert_eq!(csv.rows.len(), 3);
    let col = |row: usize, name: &str| csv.get(row, name);
    let number = |row: usize, name: &str| csv.number(row, name);
    assert_eq!(
        (0..3).map(|r| col(r, "planes")).collect::<Vec<_>>(),
        ["1", "auto", "auto"]
    );
    for column in ["plane_tolerance", "plane_budget", "fitted_planes"] {
        assert_eq!(col(0, column), "", "{column} of the even point");
    }
    assert_eq!(
        (number(1, "plane_tolerance"), number(2, "plane_tolerance")),
        (0.5, 8.0)
    );
    assert_eq!(
        (number(1, "plane_budget"), number(2, "plane_budget")),
        (300.0, 300.0)
    );
    let (fine, coarse) = (number(1, "fitted_planes"), number(2, "fitted_planes"));
    assert!(
        coarse >= 2.0 && fine >= coarse && fine <= 300.0,
        "planes chosen: {fine} at 0.5 px, {coarse} at 8 px"
    );
    assert!(number(1, "fitted_worst_error") >= 0.0);
    assert!(number(0, "volumetric_bytes") > 0.0);
    assert_eq!(
        (col(1, "volumetric_bytes"), col(2, "volumetric_bytes")),
        ("", "")
    );
    for row in 0..3 {
        assert!(number(row, "caustic_map_median_ms") > 0.0);
    }

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bench.json")).unwrap()).unwrap();
    let results = json["results"].as_array().unwrap();
    let config = |i: usize| &results[i]["config"];
    assert_eq!(config(0)["planes"], 1);
    assert!(config(0)["plane_tolerance"].is_null());
    assert_eq!(config(1)["planes"], "auto");
    assert_eq!(config(2)["plane_tolerance"], 8.0);
    assert_eq!(config(2)["plane_budget"], 300);
    let objects = results[1]["fitted_planes"].as_array().unwrap();
    let names: Vec<&str> = objects
        .iter()
        .map(|o| o["object"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "pool",
            "pool wall zmin",
            "pool wall xmax",
            "pool wall zmax",
            "pool wall xmin",
            "teapot"
        ]
    );
    let sum: u64 = objects.iter().map(|o| o["planes"].as_u64().unwrap()).sum();
    assert_eq!(sum as f64, fine, "the JSON's planes add up to the CSV's");
    for chart in ["fps", "passes", "memory"] {
        let png = image::open(dir.join(format!("{chart}.png"))).unwrap();
        assert_eq!((png.width(), png.height()), (900, 560));
    }
}

#[test]
fn bench_rejects_bad_sweeps() {
    for (args, expected) in [
        (vec!["bench", "--planes", "0"], "--planes"),
        (
            vec!["bench", "--planes", "1,fitted"],
            "expected auto or a number",
        ),
        (vec!["bench", "--objects", "9"], "--objects"),
        (vec!["bench", "--duration=0"], "--duration"),
        (
            vec!["bench", "--plane-tolerance", "0.5,0"],
            "--plane-tolerance",
        ),
        (
            vec!["bench", "--plane-tolerance", "-1"],
            "positive number of texels",
        ),
        (
            vec!["bench", "--plane-tolerance", "nan"],
            "positive number of texels",
        ),
        (vec!["bench", "--plane-budget", "0"], "--plane-budget"),
        (vec!["bench", "--plane-budget", "5000"], "--plane-budget"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_caustics"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
        assert!(
            stderr.lines().count() == 1 && stderr.contains(expected),
            "{args:?}: {stderr}"
        );
        // Usage errors exit 2 (clap's); a --duration refused after parsing, 1.
        let code = if args.contains(&"--duration=0") { 1 } else { 2 };
        assert_eq!(out.status.code(), Some(code), "{args:?}: {stderr}");
    }
}
