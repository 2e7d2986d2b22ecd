#!/usr/bin/env python3
"""Draw one moment of vinepilot's Foxglove MCAP (`DIR/vinepilot.mcap`) as a PNG: the panels
Foxglove shows for it, side by side: the Image panel (`/vinepilot/camera`, the detections
drawn), a top view of the 3D panel (`/vinepilot/scene`: trunks, row line, goals, path, and the
ground truth of a simulated run) and the Log panel (`/vinepilot/log`). It reads the file with
the Python `mcap` package and its protobuf decoder, as any reader would; it is how the picture
in `docs/foxglove.md` was made.

    V/bin/pip install mcap==1.6.0 mcap-protobuf-support==0.6.0 pillow
    V/bin/python tools/bag/view_mcap.py vinepilot-out/vinepilot.mcap --at-s 45 --out view.png
"""
import argparse

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from PIL import Image, ImageDraw


def ns_of(ts):
    return ts.seconds * 10**9 + ts.nanos


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mcap", help="a vinepilot.mcap")
    ap.add_argument("--at-s", type=float, help="seconds after the first message (default: the middle)")
    ap.add_argument("--out", required=True, help="the PNG to write")
    a = ap.parse_args()
    images, scenes, logs = [], [], []
    with open(a.mcap, "rb") as f:
        for _, ch, msg, m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            if ch.topic == "/vinepilot/camera":
                images.append((msg.log_time, m))
            elif ch.topic == "/vinepilot/scene":
                scenes.append((msg.log_time, m))
            elif ch.topic == "/vinepilot/log":
                logs.append((msg.log_time, m))
    if not images or not scenes:
        ap.error(f"{a.mcap} has no /vinepilot/camera or /vinepilot/scene messages")
    t0 = min(images[0][0], scenes[0][0])
    t1 = max(images[-1][0], scenes[-1][0])
    at = t0 + int(a.at_s * 1e9) if a.at_s is not None else (t0 + t1) // 2
    img = min(images, key=lambda x: abs(x[0] - at))[1]
    scene = min(scenes, key=lambda x: abs(x[0] - at))[1]

    W, H = 1400, 640
    out = Image.new("RGB", (W, H), (32, 34, 40))
    d = ImageDraw.Draw(out)
    # Image panel.
    cam = Image.frombytes("RGB", (img.width, img.height), bytes(img.data), "raw", "RGB", img.step)
    s = min(680 / img.width, 400 / img.height)
    cam = cam.resize((int(img.width * s), int(img.height * s)), Image.NEAREST)
    out.paste(cam, (10, 30))
    d.text((10, 8), f"Image  /vinepilot/camera  t = {(ns_of(img.timestamp) - t0) / 1e9:.1f} s", fill=(220, 220, 220))
    # Log panel.
    d.text((10, 445), "Log  /vinepilot/log", fill=(220, 220, 220))
    shown = [l for l in logs if l[0] <= at][-10:]
    for i, (t, l) in enumerate(shown):
        d.text((10, 465 + 16 * i), f"{(t - t0) / 1e9:7.1f} s  {l.message}"[:110], fill=(200, 230, 200))
    # 3D panel, from above.
    px0, py0, pw, ph = 710, 30, 680, 600
    d.text((px0, 8), "3D  /vinepilot/scene, seen from above (odom, metres)", fill=(220, 220, 220))
    panel = Image.new("RGB", (pw, ph), (24, 26, 30))
    d = ImageDraw.Draw(panel)
    pts = []
    for e in scene.entities:
        pts += [(c.pose.position.x, c.pose.position.y) for c in list(e.cylinders) + list(e.cubes)]
        for l in e.lines:
            pts += [(p.x, p.y) for p in l.points] if e.id == "path" else []
    path = [p for e in scene.entities if e.id == "path" for l in e.lines for p in l.points]
    xs, ys = [p[0] for p in pts] or [0.0], [p[1] for p in pts] or [0.0]
    # A 12 m wide window on the robot (its latest path point), the aisle in the middle.
    cx = path[-1].x if path else (min(xs) + max(xs)) / 2
    cy = (min(ys) + max(ys)) / 2
    k = pw / 12.0
    x0, y0 = cx - 5.0, cy - ph / k / 2
    to = lambda x, y: ((x - x0) * k, ph - (y - y0) * k)
    rgb = lambda c: (int(c.r * 255), int(c.g * 255), int(c.b * 255))
    for e in sorted(scene.entities, key=lambda e: e.id != "ground_truth"):
        for l in e.lines:
            d.line([to(p.x, p.y) for p in l.points], fill=rgb(l.color), width=2)
        for c in e.cubes:
            u, v = to(c.pose.position.x, c.pose.position.y)
            r = max(2, c.size.x * k / 2)
            d.rectangle([u - r, v - r, u + r, v + r], fill=rgb(c.color))
        for c in e.cylinders:
            u, v = to(c.pose.position.x, c.pose.position.y)
            r = max(2, c.size.x * k / 2)
            if c.size.z < 0.1:
                d.ellipse([u - r, v - r, u + r, v + r], outline=rgb(c.color))
            else:
                d.ellipse([u - r, v - r, u + r, v + r], fill=rgb(c.color))
    d.text((8, ph - 18), "green: trunks (ring: spread)  blue: row line  red: goals  white: path  "
           "brown / orange squares: true vines / posts", fill=(200, 200, 200))
    out.paste(panel, (px0, py0))
    out.save(a.out)
    print("wrote", a.out)


if __name__ == "__main__":
    main()
