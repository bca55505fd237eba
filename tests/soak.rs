//! A soak of `caustics view` on a private Xvfb server: cycles of a script that resizes
//! the window (a storm of resizes one frame apart among them), switches the caustic
//! method, sets 1, 16 and 64 planes, drops ripples and hot-reloads the shaders, each
//! cycle ending where it began (160x120, the planes method, 4 planes). It runs twice:
//!
//! * with `--validate`: exit 0, no validation error or warning (the viewer's count and
//!   stderr), and the live gpu-allocator allocations (`--report-memory`) the same each
//!   time the viewer is in the same state, above all at each return to the first one;
//! * without the validation layer, the same checks but validation's, and the resident
//!   set size: after the first cycle (the warm-up) it may grow by at most
//!   [`RSS_GROWTH_KIB`]. With the layer the RSS is no measure of the viewer: the layer
//!   keeps memory per rebuilt renderer (see [`RSS_GROWTH_KIB`]), so that run only
//!   prints its RSS.
//!
//! In the suite the soak is short (5 cycles, 264 frames a run, about 25 s in all on
//! 2 cores). The long soak runs as many cycles as make at least `CAUSTICS_SOAK_FRAMES`
//! frames a run (each of the two runs) and prints the allocations and RSS at the end of
//! each cycle (5000: about 11 minutes on 2 busy cores):
//!
//! ```sh
//! CAUSTICS_SOAK_FRAMES=5000 cargo test --release --test soak -- --nocapture
//! ```

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::Xvfb;

/// Small settings, so that a validated frame takes little time on lavapipe.
const SMALL: [&str; 4] = ["--texture-size", "128", "--water-grid", "32"];

/// Where every cycle starts and ends.
const FIRST_SIZE: &str = "160x120";
const FIRST_PLANES: u32 = 4;

/// Cycles of the short soak (the suite's).
const SHORT_CYCLES: usize = 5;

/// How much the RSS of the run without the validation layer may grow after the warm-up
/// cycle, over the rest of the run (its largest report against the largest of the
/// warm-up cycle). A shader compile's temporary heap (about 14 MiB) stays resident or
/// not as the allocator happens to keep it, for many cycles: so this run reloads the
/// shaders only in its warm-up cycle (twice), and the RSS measures what the frames,
/// resizes and renderer rebuilds keep. (The figures below were measured with the heap's
/// free pages returned to the system before each report, reloads every third cycle.)
///
/// Measured on lavapipe (Mesa 22.3.6, 2 cores): the first cycle takes the RSS from about
/// 116 MiB to 126 MiB (the first renderers and pipelines, shaderc's first compile).
/// After it the short soak stays within about 1 MiB of that; the long soak (93 cycles,
/// 4842 frames, 32 reloads) within 3.7 MiB, its cycle ends drifting from 125.7 to
/// 128.4 MiB. The drift comes with resizing while the UI is shown: 300 resizes between
/// 160x120 and 200x150 added 2.7 MiB with the UI and 0.4 MiB with `--no-ui`, while 300
/// renderer rebuilds (`method`) and 60 reloads added nothing beyond 0.6 MiB of noise.
/// 8 MiB is twice the long soak's growth and eight times the short soak's: a leak of
/// one tenth of a renderer's 1.8 MiB of device memory per rebuild (lavapipe's device
/// memory is host memory, and not all of it goes through gpu-allocator), with about 15
/// rebuilds a cycle, adds 2.7 MiB a cycle and fails within the short soak's four
/// cycles after the warm-up.
///
/// With the validation layer (Debian's 1.3.239) the RSS grows linearly, by about
/// 2.7 MiB a cycle (long soak: 154 MiB after the warm-up, 402 MiB after 93 cycles),
/// about 160 KiB per rebuilt renderer (160 `method` switches alone: 145 to 169 MiB;
/// 300 frames without a rebuild: nothing). heaptrack shows that memory allocated inside
/// libVkLayer_khronos_validation.so, under the recording of command buffers, and still
/// allocated after the device and the instance are destroyed: the layer's own, not
/// held for any live handle of the viewer. So the validated run checks validation and
/// the GPU allocations and only prints its RSS; the RSS is checked without the layer.
const RSS_GROWTH_KIB: u64 = 8 * 1024;

fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The state the viewer is in after a step, as far as its allocations depend on it
/// (the size is the one the viewer reports).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct State {
    image_space: bool,
    planes: u32,
}

/// One script step that is not a `wait` (each gets a `memory:` report before it).
struct Step {
    text: String,
    cycle: usize,
    /// The state once it has run.
    after: State,
}

/// Presented frames from one step to the next, unless a `wait` says otherwise.
const STEP_FRAMES: usize = 3;

/// The soak's script: `cycles` cycles, with a reload in the first (the warm-up, so that
/// shaderc's first compile is in it), and then, with `reload_throughout`, in the third
/// and in every third after it; without, a second reload in the first. Returns the
/// script, its steps and the frames it takes.
fn soak_script(cycles: usize, reload_throughout: bool) -> (String, Vec<Step>, usize) {
    let mut text = Vec::new();
    let mut steps = Vec::new();
    let mut state = State {
        image_space: false,
        planes: FIRST_PLANES,
    };
    let mut frames = 0;
    let mut gap = STEP_FRAMES;
    for cycle in 0..cycles {
        let mut cycle_steps = vec![
            "resize 200x150",
            "ripple 0.3,-0.2",
            "method",
            "resize 96x80",
            "planes 16",
            // The storm: a resize every frame, each before the last was drawn much.
            "resize 240x180",
            "wait 1",
            "resize 120x90",
            "wait 1",
            "resize 300x200",
            "wait 1",
            "resize 176x132",
            "planes 64",
            "ripple -0.4,0.1",
            // Let the ripples spread a while at 64 planes, image-space.
            "wait 12",
            "method",
            "resize 128x96",
            "planes 1",
            "resize 160x120",
            "planes 4",
        ];
        if cycle == 0 || (reload_throughout && cycle % 3 == 2) {
            cycle_steps.push("reload");
        }
        if cycle == 0 && !reload_throughout {
            cycle_steps.push("reload");
        }
        for step in cycle_steps {
            text.push(step.to_string());
            let mut words = step.split_whitespace();
            match (words.next(), words.next()) {
                (Some("wait"), Some(n)) => {
                    gap = n.parse().expect("wait N");
                    continue;
                }
                (Some("method"), _) => state.image_space = !state.image_space,
                (Some("planes"), Some(n)) => state.planes = n.parse().expect("planes N"),
                _ => {}
            }
            frames += gap;
            gap = STEP_FRAMES;
            steps.push(Step {
                text: step.to_string(),
                cycle,
                after: state,
            });
        }
    }
    // The last report comes a few frames after the last step, once it has settled.
    text.push(format!("wait {STEP_FRAMES}"));
    frames += STEP_FRAMES;
    assert_eq!(
        state,
        State {
            image_space: false,
            planes: FIRST_PLANES
        },
        "a cycle must end where it began"
    );
    (text.join("; "), steps, frames)
}

/// One `--report-memory` report: `memory: WxH ALLOCATIONS BYTES`, then `rss: KIB KiB`.
#[derive(Clone, Debug)]
struct Report {
    size: String,
    allocations: u64,
    bytes: u64,
    rss_kib: Option<u64>,
}

fn reports(stdout: &str) -> Vec<Report> {
    let mut reports: Vec<Report> = Vec::new();
    for line in stdout.lines() {
        if let Some(l) = line.strip_prefix("memory: ") {
            let words: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(words.len(), 3, "\"{line}\"");
            let number = |w: &str| {
                w.parse::<u64>()
                    .unwrap_or_else(|e| panic!("\"{line}\": {e}"))
            };
            reports.push(Report {
                size: words[0].to_string(),
                allocations: number(words[1]),
                bytes: number(words[2]),
                rss_kib: None,
            });
        } else if let Some(l) = line.strip_prefix("rss: ") {
            let kib = l
                .strip_suffix(" KiB")
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("\"{line}\": expected rss: N KiB"));
            let last = reports
                .last_mut()
                .expect("an rss line follows a memory line");
            assert!(
                last.rss_kib.is_none(),
                "two rss lines after one memory line"
            );
            last.rss_kib = Some(kib);
        }
    }
    reports
}

/// Runs the soak once, checks it and prints the allocations and RSS at each cycle's end.
fn soak(x: &Xvfb, dir: &Path, cycles: usize, validate: bool) {
    let what = if validate { "validated" } else { "unvalidated" };
    // Reloads after the warm-up only where the RSS is not judged (see RSS_GROWTH_KIB).
    let (script, steps, frames) = soak_script(cycles, validate);
    let mut args = vec![
        "view",
        "--report-memory",
        // The script decides when the run ends.
        "--frames",
        "1",
        "--size",
        FIRST_SIZE,
        "--planes",
        "4",
        "--script",
        &script,
    ];
    if validate {
        args.push("--validate");
    }
    args.extend(SMALL);
    let started = std::time::Instant::now();
    let out: Output = Command::new(env!("CARGO_BIN_EXE_caustics"))
        .args(&args)
        .current_dir(dir)
        .env("DISPLAY", &x.display)
        .env("RUST_BACKTRACE", "1")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("RUST_LOG")
        .output()
        .expect("the binary runs");
    let seconds = started.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{what} soak failed:\n{stderr}\n{stdout}"
    );
    // Validation errors and warnings, gpu-allocator's leak reports and failed reloads
    // are all logged on stderr.
    for bad in ["ERROR", "WARN", "error", "leak", "panicked"] {
        assert!(
            !stderr.contains(bad),
            "{what} soak: \"{bad}\" on stderr:\n{stderr}"
        );
    }
    if validate {
        assert!(
            stdout
                .lines()
                .any(|l| l == "validation: 0 error(s), 0 warning(s)"),
            "no \"validation: 0 error(s), 0 warning(s)\":\n{stdout}"
        );
    }
    let reloads = steps.iter().filter(|s| s.text == "reload").count();
    // The file watcher may add reloads of its own if glsl/ changes meanwhile.
    let reloaded = stdout.matches("shaders reloaded").count();
    assert!(
        reloaded >= reloads,
        "{reloaded} reloads of {reloads}:\n{stdout}"
    );

    let reports = reports(&stdout);
    // One before each step, one at the end.
    assert_eq!(reports.len(), steps.len() + 1, "{stdout}");
    let first = &reports[0];
    assert!(first.allocations > 0 && first.bytes > 0, "{stdout}");
    // Report i is the state after step i - 1; the last one the state after the last.
    let start = State {
        image_space: false,
        planes: FIRST_PLANES,
    };
    let states: Vec<State> = std::iter::once(start)
        .chain(steps.iter().map(|s| s.after))
        .collect();
    let mut seen: HashMap<(String, State), (usize, u64, u64)> = HashMap::new();
    for (i, (r, state)) in reports.iter().zip(&states).enumerate() {
        let (j, allocations, bytes) =
            *seen
                .entry((r.size.clone(), *state))
                .or_insert((i, r.allocations, r.bytes));
        assert_eq!(
            (r.allocations, r.bytes),
            (allocations, bytes),
            "{what} soak: the allocations in {} {state:?} differ between report {j} and \
             report {i} (before step {i}: {:?}):\n{stdout}",
            r.size,
            steps.get(i).map(|s| &s.text)
        );
    }
    // The end of each cycle (the first report of the next, and the last report).
    let ends: Vec<usize> = (1..steps.len())
        .filter(|&i| steps[i].cycle != steps[i - 1].cycle)
        .chain([steps.len()])
        .collect();
    assert_eq!(ends.len(), cycles);
    println!(
        "{what} soak: {cycles} cycles, {frames} frames, {} steps ({reloads} reloads) in {seconds:.0} s",
        steps.len()
    );
    let rss = |r: &Report| {
        r.rss_kib
            .map_or_else(|| "-".to_string(), |k| format!("{k} KiB"))
    };
    println!(
        "  start:    {} {} allocations, {} bytes, rss {}",
        first.size,
        first.allocations,
        first.bytes,
        rss(first)
    );
    for (cycle, &i) in ends.iter().enumerate() {
        let r = &reports[i];
        println!(
            "  cycle {cycle:>3}: {} {} allocations, {} bytes, rss {}",
            r.size,
            r.allocations,
            r.bytes,
            rss(r)
        );
        assert_eq!(
            (r.size.as_str(), r.allocations, r.bytes),
            (FIRST_SIZE, first.allocations, first.bytes),
            "{what} soak: cycle {cycle} did not end with the first report's allocations:\n{stdout}"
        );
    }
    if cfg!(target_os = "linux") {
        let kib = |range: &[Report]| {
            range
                .iter()
                .map(|r| r.rss_kib.expect("Linux reports its RSS"))
                .max()
                .expect("some report")
        };
        let warm = kib(&reports[..=ends[0]]);
        let later = kib(&reports[ends[0] + 1..]);
        let last = reports.last().and_then(|r| r.rss_kib).expect("an RSS");
        let bound = if validate {
            "not bounded: the validation layer's".to_string()
        } else {
            format!("bound {RSS_GROWTH_KIB} KiB")
        };
        println!(
            "  rss after warm-up: {warm} KiB (largest of cycle 0), largest after: {later} KiB, \
             last: {last} KiB, growth {} KiB ({bound})",
            later as i64 - warm as i64
        );
        assert!(
            validate || later <= warm + RSS_GROWTH_KIB,
            "the RSS grew from {warm} KiB to {later} KiB after the warm-up cycle:\n{stdout}"
        );
    }
}

#[test]
fn the_viewer_soaks_flat() {
    let frames_wanted: Option<usize> = std::env::var("CAUSTICS_SOAK_FRAMES")
        .ok()
        .map(|v| v.parse().expect("CAUSTICS_SOAK_FRAMES: a number of frames"));
    let cycles = match frames_wanted {
        Some(frames) => {
            let per_cycle = soak_script(2, true).2 / 2;
            frames.div_ceil(per_cycle).max(2)
        }
        None => SHORT_CYCLES,
    };
    let x = Xvfb::start();
    let dir = temp_dir("soak");
    soak(&x, &dir, cycles, true);
    soak(&x, &dir, cycles, false);
}

#[test]
fn the_script_returns_to_its_start() {
    for reload_throughout in [true, false] {
        let (text, steps, frames) = soak_script(SHORT_CYCLES, reload_throughout);
        // Every kind of step is in it, and as many reloads as intended.
        for kind in [
            "resize",
            "method",
            "planes 1",
            "planes 16",
            "planes 64",
            "ripple",
        ] {
            assert!(text.contains(kind), "{kind}");
        }
        let reloads = steps.iter().filter(|s| s.text == "reload").count();
        assert_eq!(reloads, 2, "{text}");
        assert!((200..400).contains(&frames), "{frames} frames");
    }
}
