#!/usr/bin/env python3
"""The water grid's own error: renders one object's caustic map at several water grids
and compares each with the map at the finest, as the relative RMSE of I_c over 8x8-texel
blocks (the accuracy harness's filter).

    pip install numpy OpenEXR
    tools/grid_error.py --scene assets/oblique-floor.toml --object floor \\
        --grids 64,80,128,160,192,256,384 --truth 512

Runs `target/release/caustics render --water-grid G --dump DIR --dump-format exr` per
grid (fitted planes, the defaults otherwise) into a temporary folder and prints one
line per grid: the grid, its error against the truth's grid, its mean I_c over the
truth's, and the frame's GPU time that render printed.
"""
import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import OpenEXR


def caustic(path):
    with OpenEXR.File(str(path)) as f:
        pixels = next(iter(f.channels().values())).pixels
    return np.asarray(pixels, dtype=np.float64)[..., 0]


def blocks(a, b=8):
    h, w = a.shape
    return a[: h // b * b, : w // b * b].reshape(h // b, b, w // b, b).mean(axis=(1, 3))


def render(binary, scene, grid, out):
    args = [binary, "render", "--water-grid", str(grid), "-o", str(out / "frame.png"),
            "--dump", str(out), "--dump-format", "exr"]
    if scene:
        args += ["--scene", scene]
    run = subprocess.run(args, capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"render at grid {grid} failed:\n{run.stderr}")
    ms = re.search(r"frame\s+([\d.]+) ms \(GPU\)", run.stdout + run.stderr)
    return float(ms.group(1)) if ms else float("nan")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", help="scene file (default: the embedded default scene)")
    p.add_argument("--object", required=True, help="object whose caustic map is compared")
    p.add_argument("--grids", required=True, help="water grids, comma-separated")
    p.add_argument("--truth", type=int, default=512, help="the finest grid, the truth")
    p.add_argument("--binary", default="target/release/caustics")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        grids = [int(g) for g in a.grids.split(",")]
        times = {}
        for g in grids + [a.truth]:
            (tmp / str(g)).mkdir()
            times[g] = render(a.binary, a.scene, g, tmp / str(g))
        truth = blocks(caustic(tmp / str(a.truth) / f"{a.object}-caustic.exr"))
        print(f"grid  error vs {a.truth}  mean ratio  GPU ms")
        for g in grids:
            m = blocks(caustic(tmp / str(g) / f"{a.object}-caustic.exr"))
            err = np.sqrt(((m - truth) ** 2).mean()) / truth.mean()
            print(f"{g:4d}  {err:14.4f}  {m.mean() / truth.mean():10.4f}  {times[g]:6.1f}")


if __name__ == "__main__":
    main()
