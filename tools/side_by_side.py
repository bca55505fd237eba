#!/usr/bin/env python3
"""Puts PNG pictures side by side, left to right, into one PNG (README figures).

    tools/side_by_side.py OUT.png LEFT.png RIGHT.png [MORE.png ...]

Needs Pillow (Debian: python3-pil; or pip install pillow)."""

import sys


def main() -> int:
    if len(sys.argv) < 4:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    try:
        from PIL import Image
    except ImportError:
        print("error: side_by_side.py needs Pillow: apt-get install python3-pil, or pip install pillow", file=sys.stderr)
        return 1
    out, inputs = sys.argv[1], sys.argv[2:]
    try:
        pictures = [Image.open(p).convert("RGB") for p in inputs]
    except OSError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    width = sum(p.width for p in pictures)
    height = max(p.height for p in pictures)
    sheet = Image.new("RGB", (width, height), "white")
    x = 0
    for p in pictures:
        sheet.paste(p, (x, 0))
        x += p.width
    sheet.save(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
