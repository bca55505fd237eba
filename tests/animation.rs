//! `render --frames N --fps F`: every output the `--out` path names (GIF, APNG, PNG
//! frames, MP4 through ffmpeg) holds N frames of the right size, at the times of the
//! stills `render -t` draws, and bad input writes nothing.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use common::tree;

/// A small frame: non-square, so that width and height cannot be swapped unseen.
const SMALL: [&str; 6] = [
    "--size",
    "64x48",
    "--texture-size",
    "64",
    "--water-grid",
    "16",
];
const FRAMES: u32 = 3;
/// Frame times 1, 1.25 and 1.5 s: exact in binary, as `-t` parses them.
const FPS: &str = "4";
const TIMES: [&str; 3] = ["1", "1.25", "1.5"];

fn caustics(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_caustics"));
    cmd.args(args).env("RUST_BACKTRACE", "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("the binary runs")
}

fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Fails unless the run failed with one line on stderr, `error:` and `expected`.
fn assert_clear_error(out: &Output, expected: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "should fail: {stderr}");
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    let lines: Vec<_> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected, got:\n{stderr}");
    assert!(lines[0].starts_with("error:"), "{stderr}");
    assert!(
        lines[0].contains(expected),
        "expected {expected:?} in: {stderr}"
    );
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("animation")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `render` with the small frame, `--frames 3 --fps 4` and `extra`.
fn animate(out: &Path, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let frames = FRAMES.to_string();
    let mut args = vec!["render", "--frames", &frames, "--fps", FPS];
    args.extend(SMALL);
    args.extend(extra);
    args.extend(["-o", out.to_str().unwrap()]);
    caustics(&args, env)
}

/// The three stills `render -t T -o FILE.png` draws at the animation's times, as RGB.
fn stills() -> &'static [image::RgbImage] {
    static STILLS: OnceLock<Vec<image::RgbImage>> = OnceLock::new();
    STILLS.get_or_init(|| {
        let dir = temp_dir("stills");
        TIMES
            .iter()
            .map(|t| {
                let png = dir.join(format!("still-{t}.png"));
                let mut args = vec!["render", "-t", t];
                args.extend(SMALL);
                args.extend(["-o", png.to_str().unwrap()]);
                let out = caustics(&args, &[]);
                assert_success(&out);
                image::open(&png).unwrap().to_rgb8()
            })
            .collect()
    })
}

/// Mean absolute difference of two pictures' channels, 0 to 255.
fn mean_difference(a: &image::RgbImage, b: &image::RgbImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let sum: u64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    sum as f64 / a.as_raw().len() as f64
}

/// The share of pixels whose colour differs.
fn changed_pixels(a: &image::RgbImage, b: &image::RgbImage) -> f64 {
    let changed = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    changed as f64 / (a.width() * a.height()) as f64
}

/// The water moves: each frame differs from the one before over a good share of the
/// picture (the caustics and the surface cover most of it).
fn assert_frames_move(frames: &[image::RgbImage]) {
    for (i, pair) in frames.windows(2).enumerate() {
        let share = changed_pixels(&pair[0], &pair[1]);
        assert!(
            share > 0.2,
            "frames {i} and {}: only {share:.3} of the pixels changed",
            i + 1
        );
    }
}

#[test]
fn the_png_sequence_holds_the_stills_of_the_same_times() {
    let dir = temp_dir("sequence");
    let frames = dir.join("frames");
    // A path ending in / is a folder of frames, made if missing.
    let out = animate(Path::new(&format!("{}/", frames.display())), &[], &[]);
    assert_success(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("3 frames at 4 fps"), "{stdout}");
    assert!(stdout.contains("t = 1 to 1.5 s"), "{stdout}");
    assert!(stdout.contains("GPU "), "{stdout}");
    assert_eq!(
        tree(&dir),
        [
            "frames",
            "frames/frame-0000.png",
            "frames/frame-0001.png",
            "frames/frame-0002.png"
        ]
    );
    let decoded: Vec<image::RgbImage> = (0..FRAMES)
        .map(|i| {
            image::open(frames.join(format!("frame-{i:04}.png")))
                .unwrap()
                .to_rgb8()
        })
        .collect();
    for (i, (frame, still)) in decoded.iter().zip(stills()).enumerate() {
        assert_eq!(frame.dimensions(), (64, 48), "frame {i}");
        assert!(
            frame == still,
            "frame {i} differs from the still at t = {}",
            TIMES[i]
        );
    }
    assert_frames_move(&decoded);
    // An existing folder is a sequence too, without a trailing separator.
    let out = animate(&frames, &[], &[]);
    assert_success(&out);
    assert_eq!(tree(&frames).len(), 3);
}

#[test]
fn the_gif_has_every_frame_in_order_and_loops() {
    use image::AnimationDecoder as _;
    let dir = temp_dir("gif");
    let gif = dir.join("loop.gif");
    let out = animate(&gif, &["--validate"], &[]);
    assert_success(&out);
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("animated GIF"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let bytes = std::fs::read(&gif).unwrap();
    // NETSCAPE2.0 application extension with a loop count of 0: loop for ever.
    let netscape = bytes
        .windows(11)
        .position(|w| w == b"NETSCAPE2.0")
        .expect("a looping GIF");
    assert_eq!(&bytes[netscape + 11..netscape + 16], &[3, 1, 0, 0, 0]);
    let decoder = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(bytes)).unwrap();
    let frames: Vec<image::Frame> = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), FRAMES as usize);
    let frames: Vec<image::RgbImage> = frames
        .into_iter()
        .map(|f| {
            // 1 / 4 s in the GIF's hundredths.
            assert_eq!(f.delay().numer_denom_ms(), (250, 1));
            image::DynamicImage::ImageRgba8(f.into_buffer()).to_rgb8()
        })
        .collect();
    for f in &frames {
        assert_eq!(f.dimensions(), (64, 48));
    }
    assert_frames_move(&frames);
    // Quantised to 256 colours: each frame is nearest its own still, and near it.
    for (i, f) in frames.iter().enumerate() {
        let d: Vec<f64> = stills().iter().map(|s| mean_difference(f, s)).collect();
        assert!(
            d[i] < 4.0,
            "frame {i}: mean difference {:.2} from its still",
            d[i]
        );
        for (j, dj) in d.iter().enumerate().filter(|(j, _)| *j != i) {
            assert!(d[i] < *dj, "frame {i} is nearer still {j}: {d:?}");
        }
    }
    assert_eq!(tree(&dir), ["loop.gif"], "no temporary left");
}

#[test]
fn the_apng_holds_the_stills_losslessly() {
    let dir = temp_dir("apng");
    let apng = dir.join("loop.png");
    let out = animate(&apng, &[], &[]);
    assert_success(&out);
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&apng).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let actl = reader.info().animation_control.expect("an APNG");
    assert_eq!((actl.num_frames, actl.num_plays), (FRAMES, 0));
    let mut frames = Vec::new();
    for i in 0..FRAMES {
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (64, 48), "frame {i}");
        assert_eq!(info.color_type, png::ColorType::Rgb);
        let fctl = reader.info().frame_control.expect("a frame control");
        assert_eq!((fctl.delay_num, fctl.delay_den), (1, 4), "1/4 s a frame");
        buf.truncate(info.buffer_size());
        frames.push(image::RgbImage::from_raw(64, 48, buf).unwrap());
    }
    assert!(
        reader.next_frame(&mut vec![0; 64 * 48 * 3]).is_err(),
        "a fourth frame"
    );
    for (i, (f, still)) in frames.iter().zip(stills()).enumerate() {
        assert!(f == still, "frame {i} differs from its still");
    }
    assert_frames_move(&frames);
    // With one frame, .png is today's still, not an APNG.
    let one = dir.join("one.png");
    let mut args = vec!["render", "-t", "1.25"];
    args.extend(SMALL);
    args.extend(["-o", one.to_str().unwrap()]);
    assert_success(&caustics(&args, &[]));
    let reader = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&one).unwrap()))
        .read_info()
        .unwrap();
    assert!(reader.info().animation_control.is_none());
}

/// A stand-in for ffmpeg: records its arguments and copies its input (the raw frames)
/// into its last argument, the output; or fails as ffmpeg does.
fn fake_ffmpeg(dir: &Path, fail: bool) -> PathBuf {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let script = if fail {
        "#!/bin/sh\ncat > /dev/null\necho 'Unknown encoder libx264' >&2\nexit 1\n".to_string()
    } else {
        format!(
            "#!/bin/sh\necho \"$@\" > '{}'\nfor last; do :; done\ncat > \"$last\"\n",
            dir.join("args").display()
        )
    };
    let ffmpeg = bin.join("ffmpeg");
    std::fs::write(&ffmpeg, script).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(&ffmpeg, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    bin
}

#[test]
fn an_mp4_pipes_every_frame_to_ffmpeg() {
    let dir = temp_dir("mp4");
    let bin = fake_ffmpeg(&dir, false);
    let path = format!("{}:/usr/bin:/bin", bin.display());
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let mp4 = out_dir.join("water.mp4");
    let out = animate(&mp4, &[], &[("PATH", &path)]);
    assert_success(&out);
    let args = std::fs::read_to_string(dir.join("args")).unwrap();
    for expected in [
        "-f rawvideo",
        "-pix_fmt rgb24",
        "-video_size 64x48",
        "-framerate 4",
    ] {
        assert!(args.contains(expected), "{expected:?} not in: {args}");
    }
    // ffmpeg wrote the staged temporary file, committed as the MP4.
    assert!(!args.trim_end().ends_with("water.mp4"), "{args}");
    let raw = std::fs::read(&mp4).unwrap();
    let expected: Vec<u8> = stills().iter().flat_map(|s| s.as_raw().clone()).collect();
    assert_eq!(raw.len(), expected.len(), "3 frames of 64x48 RGB");
    assert!(raw == expected, "the frames piped are not the stills");
    assert_eq!(tree(&out_dir), ["water.mp4"]);
}

#[test]
fn a_failing_ffmpeg_fails_the_command_and_writes_nothing() {
    let dir = temp_dir("mp4-fails");
    let bin = fake_ffmpeg(&dir, true);
    let path = format!("{}:/usr/bin:/bin", bin.display());
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = animate(&out_dir.join("water.mp4"), &[], &[("PATH", &path)]);
    assert_clear_error(&out, "ffmpeg failed");
    assert_clear_error(&out, "Unknown encoder libx264");
    assert!(tree(&out_dir).is_empty(), "{:?}", tree(&out_dir));
}

#[test]
fn an_mp4_without_ffmpeg_is_refused_before_rendering() {
    let dir = temp_dir("no-ffmpeg");
    let empty = dir.join("empty-bin");
    std::fs::create_dir_all(&empty).unwrap();
    let mp4 = dir.join("water.mp4");
    let out = animate(&mp4, &[], &[("PATH", empty.to_str().unwrap())]);
    assert_clear_error(&out, "needs ffmpeg, which is not on the PATH");
    assert_clear_error(&out, ".gif, .png (APNG) and a folder of PNG frames");
    assert!(
        out.stdout.is_empty(),
        "it rendered: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert_eq!(tree(&dir), ["empty-bin"]);
}

#[test]
fn bad_frames_rates_and_outputs_are_refused_and_write_nothing() {
    let dir = temp_dir("bad");
    let gif = dir.join("a.gif");
    let gif = gif.to_str().unwrap();
    let dump = dir.join("dump");
    let dump = dump.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--frames", "0", "-o", gif], "at least 1"),
        (&["--frames", "-2", "-o", gif], "--frames"),
        (&["--frames", "x", "-o", gif], "--frames"),
        (
            &["--frames", "3", "--fps", "0", "-o", gif],
            "frames per second",
        ),
        (&["--frames", "3", "--fps", "-24", "-o", gif], "--fps"),
        (
            &["--frames", "3", "--fps", "nan", "-o", gif],
            "frames per second",
        ),
        (
            &["--frames", "3", "--fps", "inf", "-o", gif],
            "frames per second",
        ),
        (
            &["--frames", "3", "--fps", "1e9", "-o", gif],
            "frames per second",
        ),
        (
            &["--frames", "3", "--dump", dump, "-o", gif],
            "--dump writes the textures of one frame",
        ),
        (
            &["--frames", "3", "-t", "1e9", "-o", gif],
            "frames 0 and 1 both fall on t = 1000000000 s",
        ),
        (
            &["--frames", "3", "--renderdoc-capture", "3", "-o", gif],
            "only 3 frame(s) are drawn",
        ),
    ];
    for (args, expected) in cases {
        let mut all = vec!["render"];
        all.extend(*args);
        let out = caustics(&all, &[]);
        assert_clear_error(&out, expected);
    }
    for name in ["a.webm", "a.jpg", "frames"] {
        let path = dir.join(name);
        let out = caustics(
            &["render", "--frames", "3", "-o", path.to_str().unwrap()],
            &[],
        );
        assert_clear_error(&out, "--out");
        assert_clear_error(&out, "a folder (a path ending in /)");
    }
    // A folder that cannot be made fails before a frame is drawn.
    std::fs::write(dir.join("taken"), "a file").unwrap();
    let out = caustics(
        &[
            "render",
            "--frames",
            "2",
            "-o",
            &format!("{}/taken/", dir.display()),
        ],
        &[],
    );
    assert_clear_error(&out, "cannot create");
    assert!(!String::from_utf8_lossy(&out.stdout).contains("frames at"));
    assert_eq!(tree(&dir), ["taken"], "something was written");
}
