#!/usr/bin/env python3
"""Where a model's post pixels called trunk lie, on a rendered set (issue 15, the card's
"Where the posts called trunk are").

    python3 tools/train/posts_where.py SCENES MASKS

SCENES is a rendered set as `vinepilot render-scenes` writes it (`scene-NNNNN.jpg` with its
`_mask.png` trunk mask, `_post.png` post mask and `_depth.png` depth in millimetres, 0 = no
reading). MASKS holds the model's trunk masks for those scenes, as `vinepilot segment --out
MASKS SCENES/scene-*[0-9].jpg` writes them (`scene-NNNNN_mask.png`, a trunk pixel at 128 or
more). Prints the share of post pixels called trunk (seg-eval's "posts as trunk"), split by
the post piece (8-connected) they lie on: its size in pixels, its median depth, how few pieces
hold most of them (the ten with their scene, place and colour), and how many lie on a
piece's 1-px border (a pixel with a non-post neighbour; the frame's edge does not count) or
within 1.5 px of a true trunk pixel.

Development only (the trainer's venv: its masks are read as `data.py` reads them).
"""
import argparse
import os
import sys

import numpy as np
from PIL import Image
from scipy import ndimage as nd

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from data import read_masks  # noqa: E402  (the trainer's reading of a scene's masks)


def fail(msg):
    print(f"posts_where.py: {msg}", file=sys.stderr)
    sys.exit(2)


def read(path, what):
    try:
        return np.array(Image.open(path))
    except OSError as e:
        fail(f"cannot read {what} {path}: {e.strerror or e}")
    except ValueError as e:
        fail(f"cannot read {what} {path}: {e}")


def pct(a, b):
    """a as a percentage of b, as text ("-" when b is 0)."""
    return f"{100.0 * a / b:.1f} %" if b else "-"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", help="a rendered set (scene-NNNNN.jpg, _mask.png, _post.png, _depth.png)")
    ap.add_argument("masks", help="the model's trunk masks of those scenes (scene-NNNNN_mask.png)")
    a = ap.parse_args()
    try:
        names = os.listdir(a.scenes)
    except OSError as e:
        fail(f"cannot list SCENES {a.scenes}: {e.strerror or e}")
    stems = sorted(f[:-4] for f in names if f.startswith("scene-") and f.endswith(".jpg"))
    if not stems:
        fail(f"expected scene-NNNNN.jpg files in {a.scenes}, found none")
    eight = np.ones((3, 3), bool)
    # One row a post piece: pixels, pixels called trunk, median depth (m, nan without a
    # reading), scene, centroid (x, y px), mean colour (RGB).
    pieces = []
    total = called = border = beside = 0
    for s in stems:
        rgb = read(f"{a.scenes}/{s}.jpg", "scene")
        try:
            gt, post = read_masks(f"{a.scenes}/{s}")
        except OSError as e:
            fail(f"cannot read {s}'s trunk or post mask in {a.scenes}: {e.strerror or e}")
        if post is None:
            fail(f"expected {s}_post.png in {a.scenes}: a rendered set has a post mask per scene")
        gt, post = gt > 0, post > 0
        pred = read(f"{a.masks}/{s}_mask.png", "model mask") >= 128
        depth = read(f"{a.scenes}/{s}_depth.png", "depth").astype(float) / 1000.0
        for what, img in [("trunk mask", gt), ("post mask", post), ("model mask", pred), ("depth", depth)]:
            if img.shape[:2] != rgb.shape[:2]:
                fail(f"{s}'s {what} is {img.shape[1]}x{img.shape[0]}, expected the scene's "
                     f"{rgb.shape[1]}x{rgb.shape[0]}")
        post &= ~gt
        if not post.any():
            continue
        on = post & pred
        total += int(post.sum())
        called += int(on.sum())
        # A piece's border: its pixels with a non-post 8-neighbour (the frame's edge is not one).
        border += int((on & ~nd.binary_erosion(post, structure=eight, border_value=1)).sum())
        if gt.any():
            beside += int((on & (nd.distance_transform_edt(~gt) <= 1.5)).sum())
        lab, n = nd.label(post, structure=eight)
        for k in range(1, n + 1):
            m = lab == k
            d = depth[m]
            d = d[d > 0]
            ys, xs = np.nonzero(m)
            colour = rgb[m].reshape(-1, rgb.shape[2] if rgb.ndim == 3 else 1).mean(0)
            pieces.append((int(m.sum()), int((m & pred).sum()), float(np.median(d)) if d.size else np.nan,
                           s, (int(xs.mean()), int(ys.mean())), [int(c) for c in colour[:3]]))
    if total == 0:
        fail(f"no post pixels in {a.scenes}'s masks")
    print(f"{len(stems)} scenes, {len(pieces)} post pieces, {total} post px, called trunk {called} "
          f"({pct(called, total)})")
    if called == 0:
        return
    print(f"  on a piece's 1-px border: {pct(border, called)} of them; within 1.5 px of a "
          f"true trunk pixel: {pct(beside, called)}")
    px = np.array([p[0] for p in pieces])
    hit = np.array([p[1] for p in pieces])
    dep = np.array([p[2] for p in pieces])
    for lo, hi in [(0, 50), (50, 200), (200, 1000), (1000, None)]:
        m = (px >= lo) & (True if hi is None else px < hi)
        print(f"  pieces of {lo}{'+' if hi is None else f'-{hi}'} px: {m.sum()}, called at "
              f"{pct(hit[m].sum(), px[m].sum())}, {pct(hit[m].sum(), called)} of all called")
    for lo, hi in [(0, 2), (2, 4.5), (4.5, 8), (8, None)]:
        m = (dep >= lo) & (True if hi is None else dep < hi)
        print(f"  median depth {lo}{'+' if hi is None else f'-{hi}'} m: {m.sum()} pieces, called at "
              f"{pct(hit[m].sum(), px[m].sum())}, {pct(hit[m].sum(), called)} of all called")
    m = np.isnan(dep)
    print(f"  no depth reading: {m.sum()} pieces, {pct(hit[m].sum(), called)} of all called")
    order = np.argsort(-hit, kind="stable")
    for k in (10, 20, 50):
        print(f"  the {k} pieces with most called: {pct(hit[order[:k]].sum(), called)} of all called")
    print("  the ten: scene, centroid (x, y px), px, called, median depth, mean colour (RGB)")
    for i in order[:10]:
        _, _, _, s, (x, y), col = pieces[i]
        print(f"    {s} ({x:3d}, {y:3d})  {px[i]:6d}  {pct(hit[i], px[i]):>7}  {dep[i]:5.2f} m  {col}")


if __name__ == "__main__":
    main()
