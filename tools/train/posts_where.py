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
hold most of them, and how many lie on a piece's 1-px border or beside a true trunk pixel.

Development only (numpy, pillow, scipy from the trainer's venv).
"""
import os
import sys

import numpy as np
from PIL import Image
from scipy import ndimage as nd


def fail(msg):
    print(f"posts_where.py: {msg}", file=sys.stderr)
    sys.exit(2)


def read(path, what):
    try:
        return np.array(Image.open(path))
    except (OSError, ValueError) as e:
        fail(f"cannot read {what} {path}: {e}")


def main():
    if len(sys.argv) != 3:
        fail("expected two arguments: SCENES (a rendered set) and MASKS (the model's masks)")
    scenes, masks = sys.argv[1], sys.argv[2]
    stems = sorted(f[:-4] for f in os.listdir(scenes) if f.startswith("scene-") and f.endswith(".jpg"))
    if not stems:
        fail(f"expected scene-NNNNN.jpg files in {scenes}, found none")
    eight = np.ones((3, 3), bool)
    pieces = []  # (pixels, called trunk, median depth m or nan, scene)
    total = called = border = beside = 0
    for s in stems:
        gt = read(f"{scenes}/{s}_mask.png", "trunk mask") > 0
        post = (read(f"{scenes}/{s}_post.png", "post mask") > 0) & ~gt
        pred = read(f"{masks}/{s}_mask.png", "model mask") >= 128
        depth = read(f"{scenes}/{s}_depth.png", "depth").astype(float) / 1000.0
        if pred.shape != post.shape:
            fail(f"{masks}/{s}_mask.png is {pred.shape[1]}x{pred.shape[0]}, expected the scene's "
                 f"{post.shape[1]}x{post.shape[0]}")
        if not post.any():
            continue
        hit = post & pred
        total += int(post.sum())
        called += int(hit.sum())
        border += int((hit & ~nd.binary_erosion(post, structure=eight)).sum())
        beside += int((hit & (nd.distance_transform_edt(~gt) <= 1.5)).sum())
        lab, n = nd.label(post, structure=eight)
        for k in range(1, n + 1):
            m = lab == k
            d = depth[m]
            d = d[d > 0]
            pieces.append((int(m.sum()), int((m & pred).sum()), float(np.median(d)) if d.size else np.nan, s))
    if total == 0:
        fail(f"no post pixels in {scenes}'s masks")
    pct = lambda a, b: 100.0 * a / max(b, 1)
    print(f"{len(stems)} scenes, {len(pieces)} post pieces, {total} post px, called trunk {called} "
          f"({pct(called, total):.2f} %)")
    if called == 0:
        return
    print(f"  on a piece's 1-px border: {pct(border, called):.1f} % of them; within 1.5 px of a "
          f"true trunk pixel: {pct(beside, called):.1f} %")
    px = np.array([p[0] for p in pieces])
    hit = np.array([p[1] for p in pieces])
    dep = np.array([p[2] for p in pieces])
    for lo, hi in [(0, 50), (50, 200), (200, 1000), (1000, None)]:
        m = (px >= lo) & (px < hi if hi else True)
        print(f"  pieces of {lo}{f'-{hi}' if hi else '+'} px: {m.sum()}, called at {pct(hit[m].sum(), px[m].sum()):.1f} %, "
              f"{pct(hit[m].sum(), called):.1f} % of all called")
    for lo, hi in [(0, 2), (2, 4.5), (4.5, 8), (8, None)]:
        m = (dep >= lo) & (dep < hi if hi else True)
        print(f"  median depth {lo}{f'-{hi}' if hi else '+'} m: {m.sum()} pieces, called at "
              f"{pct(hit[m].sum(), px[m].sum()):.1f} %, {pct(hit[m].sum(), called):.1f} % of all called")
    m = np.isnan(dep)
    print(f"  no depth reading: {m.sum()} pieces, {pct(hit[m].sum(), called):.1f} % of all called")
    order = np.argsort(-hit, kind="stable")
    for k in (10, 20, 50):
        print(f"  the {k} pieces with most called: {pct(hit[order[:k]].sum(), called):.1f} % of all called")
    print("  the ten: scene, px, called %, median depth m")
    for i in order[:10]:
        print(f"    {pieces[i][3]}  {px[i]:6d}  {pct(hit[i], px[i]):5.1f} %  {dep[i]:5.2f}")


if __name__ == "__main__":
    main()
