#!/usr/bin/env python3
"""Renders the Mitsuba 3 scene that `caustics export --format mitsuba --out DIR` wrote.

    pip install mitsuba
    tools/render_mitsuba.py DIR                      # DIR/mitsuba.exr and DIR/mitsuba.png
    tools/render_mitsuba.py DIR --spp 4096 --beside frame.png   # and a side-by-side

The EXR holds Mitsuba's radiance; the PNG is tone-mapped as the renderer's frame is
(pi L / E0, then 1 - exp(-x), then sRGB), so that the two can be put side by side.

The scene's sun is a directional (delta) light. Seen through the water from a pinhole
camera, the caustics are sun, water, diffuse surface, water, eye paths, which no
Mitsuba 3 integrator samples from a delta light (scene.xml says why). So by default
the sun is replaced by a distant disc of the same irradiance E0 on a plane across the
light, --sun-radius-deg in angular radius (the real sun's is 0.27 degrees): directions
sampled at a diffuse surface meet it through the water. A larger disc converges faster
and blurs the caustics more; --sun-radius-deg 0 keeps the directional sun.
"""

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scene_dir", type=Path, help="folder of scene.xml (export --format mitsuba)")
    p.add_argument("--spp", type=int, default=1024, help="samples per pixel (default 1024)")
    p.add_argument("--max-depth", type=int, default=12, help="longest path (default 12)")
    p.add_argument(
        "--sun-radius-deg",
        type=float,
        default=1.0,
        help="angular radius of the disc that replaces the directional sun, degrees "
        "(default 1; 0 keeps the directional sun)",
    )
    p.add_argument(
        "--variant",
        help="Mitsuba variant (default: the first of cuda_ad_rgb, llvm_ad_rgb, scalar_rgb "
        "that starts)",
    )
    p.add_argument("--out", type=Path, help="PNG to write (default DIR/mitsuba.png; the EXR beside it)")
    p.add_argument("--beside", type=Path, help="the renderer's frame (PNG): also write OUT-beside.png, it and Mitsuba's side by side")
    args = p.parse_args()
    if args.spp < 1 or args.max_depth < 1:
        p.error("--spp and --max-depth must be at least 1")
    if not (0.0 <= args.sun_radius_deg < 45.0):
        p.error("--sun-radius-deg must be in [0, 45)")
    return args


def fail(message):
    print(f"error: {message}", file=sys.stderr)
    sys.exit(1)


def triple(text):
    values = [float(v) for v in text.replace(",", " ").split()]
    if len(values) == 1:
        values *= 3
    if len(values) != 3:
        raise ValueError(f"expected three numbers, got {text!r}")
    return values


def scene_bounds(root, scene_dir):
    """The centre and radius of every OBJ file's vertices."""
    lo = [math.inf] * 3
    hi = [-math.inf] * 3
    for s in root.iter("string"):
        if s.get("name") != "filename":
            continue
        with open(scene_dir / s.get("value"), encoding="utf-8") as f:
            for line in f:
                if line.startswith("v "):
                    p = [float(v) for v in line.split()[1:4]]
                    lo = [min(a, b) for a, b in zip(lo, p)]
                    hi = [max(a, b) for a, b in zip(hi, p)]
    if lo[0] > hi[0]:
        return [0.0, 0.0, 0.0], 1.0
    centre = [(a + b) / 2 for a, b in zip(lo, hi)]
    radius = math.dist(lo, hi) / 2
    return centre, max(radius, 1e-3)


def sun_disc(direction, e0, radius_deg, centre, scene_radius):
    """A disc far along -direction whose radiance gives irradiance E0 on a plane across
    the light: a disc of angular radius a and radiance L gives pi L sin^2(a)."""
    a = math.radians(radius_deg)
    n = math.sqrt(sum(d * d for d in direction))
    d = [c / n for c in direction]
    distance = 1000.0 * scene_radius
    origin = [c - distance * di for c, di in zip(centre, d)]
    # Any up not along the light.
    axis = min(range(3), key=lambda i: abs(d[i]))
    up = [1.0 if i == axis else 0.0 for i in range(3)]
    radiance = e0 / (math.pi * math.sin(a) ** 2)
    fmt = lambda v: ", ".join(repr(float(x)) for x in v)
    shape = ET.Element("shape", type="disk", id="sun-disc")
    t = ET.SubElement(shape, "transform", name="to_world")
    ET.SubElement(t, "scale", value=repr(distance * math.tan(a)))
    # The disc's normal (+z) along the light, which it emits along.
    ET.SubElement(t, "lookat", origin=fmt(origin), target=fmt(centre), up=fmt(up))
    bsdf = ET.SubElement(shape, "bsdf", type="diffuse")
    ET.SubElement(bsdf, "rgb", name="reflectance", value="0, 0, 0")
    em = ET.SubElement(shape, "emitter", type="area")
    ET.SubElement(em, "rgb", name="radiance", value=fmt([radiance] * 3))
    return shape


def main():
    args = parse_args()
    try:
        import mitsuba as mi
        import numpy as np
    except ImportError as e:
        fail(
            f"cannot import {e.name or 'mitsuba'}: this script needs Mitsuba 3 "
            "(pip install mitsuba) and numpy"
        )

    scene_dir = args.scene_dir.resolve()
    xml_path = scene_dir / "scene.xml"
    if not xml_path.is_file():
        fail(f"{xml_path} not found: write it with caustics export --format mitsuba --out {args.scene_dir}")
    root = ET.parse(xml_path).getroot()
    sun = root.find("emitter[@type='directional']")
    if sun is None:
        fail(f"{xml_path} has no directional sun")
    direction = triple(sun.find("vector[@name='direction']").get("value"))
    e0 = triple(sun.find("rgb[@name='irradiance']").get("value"))[0]

    if args.sun_radius_deg > 0:
        centre, radius = scene_bounds(root, scene_dir)
        root.remove(sun)
        root.append(sun_disc(direction, e0, args.sun_radius_deg, centre, radius))
    # Absolute file names: the scene is loaded from a string.
    for s in root.iter("string"):
        if s.get("name") == "filename":
            s.set("value", str(scene_dir / s.get("value")))

    variants = [args.variant] if args.variant else ["cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb"]
    for v in variants:
        try:
            mi.set_variant(v)
            break
        except Exception as e:  # a variant that is not built or has no device
            last = e
    else:
        fail(f"no Mitsuba variant of {', '.join(variants)} starts: {last}")
    print(f"mitsuba {mi.__version__}, variant {mi.variant()}, {args.spp} spp", file=sys.stderr)

    scene = mi.load_string(
        ET.tostring(root, encoding="unicode"), spp=str(args.spp), max_depth=str(args.max_depth)
    )
    image = np.array(mi.render(scene), dtype=np.float32)[..., :3]

    out = args.out or scene_dir / "mitsuba.png"
    mi.Bitmap(image).write(str(out.with_suffix(".exr")))
    # As the renderer shows a frame: in units of E0, 1 - exp(-x), then sRGB.
    shown = 1.0 - np.exp(-math.pi * image / (e0 if e0 > 0 else 1.0))
    mi.util.write_bitmap(str(out), shown, write_async=False)
    print(f"wrote {out.with_suffix('.exr')} and {out}")
    if args.beside:
        frame = np.array(mi.Bitmap(str(args.beside)).convert(
            mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False))
        if frame.shape[:2] != shown.shape[:2]:
            fail(f"{args.beside} is {frame.shape[1]}x{frame.shape[0]}, the render "
                 f"{shown.shape[1]}x{shown.shape[0]}: export and render at the same --size")
        beside = out.with_name(out.stem + "-beside.png")
        mi.util.write_bitmap(str(beside), np.concatenate([frame[..., :3], shown], axis=1),
                             write_async=False)
        print(f"wrote {beside} (the renderer's frame, then Mitsuba's)")


if __name__ == "__main__":
    main()
