//! Animations (`render --frames N --fps F`): which output an `--out` path names, the
//! times of the frames, and the encoders that turn the frames one renderer draws into
//! that output (an animated GIF, an APNG, a numbered PNG sequence, or an MP4 made by
//! `ffmpeg`), every file staged in [`Staged`] so that a failure leaves nothing.
//!
//! The convention, by `--out`:
//! - a path ending in `/`, or an existing folder: `frame-0000.png`, `frame-0001.png`, ...
//!   in it (at least four digits, more when N needs them);
//! - `.gif`: an animated GIF that loops, delays in whole hundredths of a second;
//! - `.png`: one frame is today's still PNG; more are an APNG that loops;
//! - `.mp4`: H.264 (or `ffmpeg`'s default MP4 codec) made by `ffmpeg`, which must be on
//!   the `PATH`; it is looked for before anything is rendered.

use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::Context as _;
use image::RgbaImage;

use crate::output::Staged;

/// Fewest and most frames per second `--fps` takes: the delays of both animated
/// formats (GIF: hundredths of a second in 16 bits) hold every rate in between.
pub const FPS_RANGE: (f64, f64) = (0.01, 1000.0);

/// What `--out` names.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// One PNG: a still for one frame, an APNG for more.
    Png(PathBuf),
    /// An animated GIF.
    Gif(PathBuf),
    /// An MP4 encoded by `ffmpeg`.
    Mp4(PathBuf),
    /// A folder of numbered PNG frames.
    Sequence(PathBuf),
}

/// What `--out` may be, for the messages that refuse anything else.
pub const OUT_FORMS: &str = "use a .png file name (a still, or with --frames an APNG), \
     .gif, .mp4, or a folder (a path ending in /) for numbered PNG frames";

impl Target {
    /// The output `out` names: a folder when it ends in a separator or is one, else by
    /// its extension (any case).
    pub fn of(out: &Path) -> Result<Target, String> {
        let text = out.as_os_str().to_string_lossy();
        if text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) || out.is_dir() {
            return Ok(Target::Sequence(out.to_path_buf()));
        }
        let extension = out
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("png") => Ok(Target::Png(out.to_path_buf())),
            Some("gif") => Ok(Target::Gif(out.to_path_buf())),
            Some("mp4") => Ok(Target::Mp4(out.to_path_buf())),
            _ => Err(format!(
                "cannot tell what to write from {text:?}: {OUT_FORMS}"
            )),
        }
    }

    pub fn path(&self) -> &Path {
        match self {
            Target::Png(p) | Target::Gif(p) | Target::Mp4(p) | Target::Sequence(p) => p,
        }
    }

    /// What is written, for `frames` frames, in words.
    pub fn describe(&self, frames: u32) -> &'static str {
        match self {
            Target::Png(_) if frames == 1 => "PNG",
            Target::Png(_) => "animated PNG",
            Target::Gif(_) if frames == 1 => "GIF",
            Target::Gif(_) => "animated GIF",
            Target::Mp4(_) => "MP4 (ffmpeg)",
            Target::Sequence(_) => "PNG frames",
        }
    }

    /// The `ffmpeg` an MP4 needs, found on the `PATH`; `None` for the other outputs.
    /// Fails, before anything is rendered, where there is none.
    pub fn encoder(&self) -> anyhow::Result<Option<PathBuf>> {
        match self {
            Target::Mp4(path) => find_on_path("ffmpeg").map(Some).ok_or_else(|| {
                anyhow::anyhow!(
                    "{} needs ffmpeg, which is not on the PATH; .gif, .png (APNG) and a \
                     folder of PNG frames (--out ending in /) are written without it",
                    path.display()
                )
            }),
            _ => Ok(None),
        }
    }
}

/// `--frames N --fps F` from `--time T`: frame `i` is drawn at `T + i / F`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timeline {
    pub start: f32,
    pub frames: u32,
    pub fps: f64,
}

impl Timeline {
    /// Refuses a rate outside [`FPS_RANGE`], and frames so far from 0 s that two of
    /// them would fall on the same time (the renderer's times are `f32`).
    pub fn new(start: f32, frames: u32, fps: f64) -> anyhow::Result<Timeline> {
        anyhow::ensure!(frames >= 1, "--frames must be at least 1");
        anyhow::ensure!(
            fps.is_finite() && (FPS_RANGE.0..=FPS_RANGE.1).contains(&fps),
            "--fps must be a number of frames per second from {} to {}, got {fps}",
            FPS_RANGE.0,
            FPS_RANGE.1
        );
        let timeline = Timeline { start, frames, fps };
        if let Some(i) = (1..frames).find(|&i| timeline.time(i) == timeline.time(i - 1)) {
            anyhow::bail!(
                "frames {} and {i} both fall on t = {} s at {fps} fps (times are 32-bit \
                 floats): use a --time nearer 0 or a lower --fps",
                i - 1,
                timeline.time(i)
            );
        }
        Ok(timeline)
    }

    /// The time of frame `i`, in seconds (summed in f64, so frame `i` is the still
    /// `render -t` draws at the printed time).
    pub fn time(&self, i: u32) -> f32 {
        (f64::from(self.start) + f64::from(i) / self.fps) as f32
    }

    /// The GIF delay of a frame: `1 / fps` in whole hundredths of a second, at least 2
    /// (browsers play shorter delays as 10).
    pub fn gif_delay_cs(&self) -> u16 {
        (100.0 / self.fps).round().clamp(2.0, f64::from(u16::MAX)) as u16
    }

    /// The APNG delay of a frame, `numerator / denominator` seconds: `1 / fps` exactly
    /// for a whole rate, else in milliseconds (or whole seconds when those overflow).
    pub fn apng_delay(&self) -> (u16, u16) {
        let fps = self.fps;
        if fps.fract() == 0.0 {
            return (1, fps as u16);
        }
        let ms = (1000.0 / fps).round();
        if ms <= f64::from(u16::MAX) {
            (ms.max(1.0) as u16, 1000)
        } else {
            ((1.0 / fps).round() as u16, 1)
        }
    }
}

/// Draws every frame of `timeline` with `draw` (frame index and time to the picture)
/// and stages the output `target` names into `staged`. `encoder` is `ffmpeg` for an
/// MP4 ([`Target::encoder`]). Files are opened (and a sequence's folder made) before
/// the first frame is drawn, so that a path that cannot be written fails first.
pub fn write(
    staged: &mut Staged,
    target: &Target,
    timeline: &Timeline,
    encoder: Option<&Path>,
    mut draw: impl FnMut(u32, f32) -> anyhow::Result<RgbaImage>,
) -> anyhow::Result<()> {
    let frames = timeline.frames;
    match target {
        Target::Png(path) if frames == 1 => {
            let frame = draw(0, timeline.time(0))?;
            staged.image(path, &frame)
        }
        Target::Sequence(dir) => {
            staged.create_dir(dir)?;
            let digits = (frames - 1).max(1).ilog10() as usize + 1;
            for i in 0..frames {
                let frame = draw(i, timeline.time(i))?;
                let name = format!("frame-{i:0width$}.png", width = digits.max(4));
                staged.image(&dir.join(name), &frame)?;
            }
            Ok(())
        }
        Target::Gif(path) => {
            let mut file = staged.start(path)?;
            // Encoded in memory: the GIF encoder writes its trailer when dropped, where
            // a write error would be lost.
            let mut bytes = Vec::new();
            {
                use image::codecs::gif::{GifEncoder, Repeat};
                // NeuQuant's sampling factor 10: the gif crate's recommended balance.
                let mut gif = GifEncoder::new_with_speed(&mut bytes, 10);
                gif.set_repeat(Repeat::Infinite)?;
                let delay =
                    image::Delay::from_numer_denom_ms(u32::from(timeline.gif_delay_cs()) * 10, 1);
                for i in 0..frames {
                    let frame = draw(i, timeline.time(i))?;
                    check_dimensions(&frame, u32::from(u16::MAX), "GIF")?;
                    gif.encode_frame(image::Frame::from_parts(frame, 0, 0, delay))?;
                }
            }
            file.writer.write_all(&bytes)?;
            staged.finish(file)
        }
        Target::Png(path) => {
            let mut file = staged.start(path)?;
            let first = draw(0, timeline.time(0))?;
            let (width, height) = first.dimensions();
            let mut png = png::Encoder::new(&mut file.writer, width, height);
            png.set_color(png::ColorType::Rgb);
            png.set_depth(png::BitDepth::Eight);
            png.set_animated(frames, 0)?;
            let (numerator, denominator) = timeline.apng_delay();
            png.set_frame_delay(numerator, denominator)?;
            let mut writer = png.write_header()?;
            writer.write_image_data(&rgb(&first))?;
            for i in 1..frames {
                let frame = draw(i, timeline.time(i))?;
                anyhow::ensure!(frame.dimensions() == (width, height), "frame size changed");
                writer.write_image_data(&rgb(&frame))?;
            }
            writer.finish()?;
            staged.finish(file)
        }
        Target::Mp4(path) => {
            let ffmpeg = encoder.context("an MP4 needs ffmpeg")?;
            let file = staged.start(path)?;
            encode_mp4(ffmpeg, file.temporary_path(), timeline, draw)?;
            staged.finish(file)
        }
    }
}

/// Pipes every frame to `ffmpeg` as raw RGB, which writes the MP4 into `out`.
fn encode_mp4(
    ffmpeg: &Path,
    out: &Path,
    timeline: &Timeline,
    mut draw: impl FnMut(u32, f32) -> anyhow::Result<RgbaImage>,
) -> anyhow::Result<()> {
    let first = draw(0, timeline.time(0))?;
    let (width, height) = first.dimensions();
    let mut child = Command::new(ffmpeg)
        .args(["-hide_banner", "-loglevel", "error", "-nostats", "-y"])
        .args(["-f", "rawvideo", "-pix_fmt", "rgb24"])
        .args(["-video_size", &format!("{width}x{height}")])
        .args(["-framerate", &timeline.fps.to_string(), "-i", "pipe:0"])
        // yuv420p, which every player decodes, needs even sizes.
        .args([
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
        ])
        .args(["-movflags", "+faststart", "-f", "mp4"])
        .arg(out)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot run {}", ffmpeg.display()))?;
    // Read while frames are written, so that a full stderr pipe cannot stall ffmpeg.
    let mut stderr = child.stderr.take().context("ffmpeg's stderr")?;
    let messages = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    let mut stdin = child.stdin.take().context("ffmpeg's stdin")?;
    let mut fed = stdin.write_all(&rgb(&first)).map_err(anyhow::Error::from);
    for i in 1..timeline.frames {
        if fed.is_err() {
            break;
        }
        fed = draw(i, timeline.time(i)).and_then(|frame| {
            anyhow::ensure!(frame.dimensions() == (width, height), "frame size changed");
            Ok(stdin.write_all(&rgb(&frame))?)
        });
    }
    drop(stdin);
    let status = child.wait().context("ffmpeg did not finish")?;
    let messages = messages.join().unwrap_or_default();
    if !status.success() {
        let last = messages.lines().rev().find(|l| !l.trim().is_empty());
        anyhow::bail!(
            "ffmpeg failed ({status}){}",
            last.map(|l| format!(": {}", l.trim())).unwrap_or_default()
        );
    }
    // A frame that failed to draw fails the command, not only ffmpeg's input.
    fed.context("cannot feed ffmpeg")
}

/// The frame without its alpha (always opaque): what the animated formats store.
fn rgb(frame: &RgbaImage) -> Vec<u8> {
    frame
        .as_raw()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect()
}

fn check_dimensions(frame: &RgbaImage, most: u32, format: &str) -> anyhow::Result<()> {
    let (w, h) = frame.dimensions();
    anyhow::ensure!(
        w <= most && h <= most,
        "a {format} is at most {most} pixels a side, the frame is {w}x{h}"
    );
    Ok(())
}

/// The first executable file named `program` in a folder of the `PATH`.
pub fn find_on_path(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .filter(|dir| !dir.as_os_str().is_empty())
        .map(|dir| dir.join(program))
        .find(|candidate| is_executable(candidate))
}

fn is_executable(path: &Path) -> bool {
    let Ok(meta) = std::fs::metadata(path) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        meta.is_file() && meta.permissions().mode() & 0o111 != 0
    }
    #[cfg(not(unix))]
    {
        meta.is_file()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_out_path_names_the_output() {
        let dir = tempfile::tempdir().unwrap();
        let existing = dir.path().to_path_buf();
        for (out, want) in [
            ("a.png", Target::Png("a.png".into())),
            ("a.PNG", Target::Png("a.PNG".into())),
            ("x/loop.gif", Target::Gif("x/loop.gif".into())),
            ("m.Mp4", Target::Mp4("m.Mp4".into())),
            ("frames/", Target::Sequence("frames/".into())),
        ] {
            assert_eq!(Target::of(Path::new(out)).unwrap(), want, "{out}");
        }
        assert_eq!(
            Target::of(&existing).unwrap(),
            Target::Sequence(existing.clone())
        );
        for bad in ["frame", "frame.jpg", "a.gif.txt", "movie.mkv"] {
            let e = Target::of(Path::new(bad)).unwrap_err();
            assert!(e.contains(".png") && e.contains(".gif"), "{bad}: {e}");
        }
    }

    #[test]
    fn frame_times_step_by_one_over_the_rate() {
        let t = Timeline::new(1.0, 4, 4.0).unwrap();
        let times: Vec<f32> = (0..4).map(|i| t.time(i)).collect();
        assert_eq!(times, [1.0, 1.25, 1.5, 1.75]);
        // As `-t 1.1` parses: the time printed is the time drawn.
        assert_eq!(Timeline::new(1.0, 2, 10.0).unwrap().time(1), 1.1f32);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 0.001, 1001.0] {
            let e = Timeline::new(0.0, 2, bad).unwrap_err().to_string();
            assert!(e.contains("--fps"), "{bad}: {e}");
        }
        assert!(Timeline::new(0.0, 0, 30.0).is_err());
        let e = Timeline::new(1e9, 3, 30.0).unwrap_err().to_string();
        assert!(
            e.contains("frames 0 and 1 both fall on t = 1000000000 s"),
            "{e}"
        );
        assert!(Timeline::new(1e9, 1, 30.0).is_ok(), "a still at any time");
        assert!(Timeline::new(1e5, 3, 30.0).is_ok());
    }

    #[test]
    fn delays_follow_the_rate() {
        let at = |fps| Timeline::new(0.0, 2, fps).unwrap();
        assert_eq!(at(24.0).gif_delay_cs(), 4);
        assert_eq!(at(10.0).gif_delay_cs(), 10);
        assert_eq!(at(100.0).gif_delay_cs(), 2, "at least 2 hundredths");
        assert_eq!(at(0.01).gif_delay_cs(), 10000);
        assert_eq!(at(24.0).apng_delay(), (1, 24));
        assert_eq!(at(29.97).apng_delay(), (33, 1000));
        assert_eq!(at(0.5).apng_delay(), (2000, 1000));
        assert_eq!(at(0.01).apng_delay(), (100, 1));
    }

    #[test]
    fn only_an_executable_file_counts_as_a_program() {
        let dir = tempfile::tempdir().unwrap();
        let tool = dir.path().join("tool");
        assert!(!is_executable(&tool), "missing");
        assert!(!is_executable(dir.path()), "a folder");
        std::fs::write(&tool, "#!/bin/sh\n").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            std::fs::set_permissions(&tool, std::fs::Permissions::from_mode(0o644)).unwrap();
            assert!(!is_executable(&tool), "not executable");
            std::fs::set_permissions(&tool, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
        assert!(is_executable(&tool));
    }
}
