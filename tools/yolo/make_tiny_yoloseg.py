#!/usr/bin/env python3
"""Make the tiny YOLOv8-seg ONNX fixture that `targets/host/tests/yolo.rs` checks vinepilot's
YOLOv8-seg decoder against.

    pip install ultralytics onnxruntime        # development only
    python3 tools/yolo/make_tiny_yoloseg.py --out targets/host/tests/fixtures/yolo

It builds a YOLOv8-seg network from the tiny custom yaml below (one class, "trunk"; widths ×1/8,
so the ONNX stays small) and trains it for a few epochs (seeded, CPU) on 160 rendered vineyard
scenes (`vinepilot render-scenes --seed 11`; polygons from their masks): the fixture is about
the export format and its decoding, not about accuracy, but a trained head gives boxes, scores
and masks that mean something (an untrained one gives tied scores and empty boxes). It exports it as Ultralytics
does for a Roboflow-trained model (`model.export(format="onnx")`: static shape, opset 17, no NMS
inside: `output0` [1, 4+nc+32, N], `output1` [1, 32, H/4, W/4]), runs onnxruntime on a fixed
input, and decodes that output with Ultralytics' own `non_max_suppression` and `process_mask`.
Writes:

- `tiny-yoloseg.onnx` (and the yaml it came from);
- `input.bin`: the input, float32 little-endian, [1, 3, H, W];
- `ort_output0.bin`, `ort_output1.bin`: onnxruntime's outputs, float32 little-endian;
- `reference.json`: shapes, the thresholds, and Ultralytics' detections: box (x1, y1, x2, y2,
  input pixels), score, class, and each mask at prototype resolution as a list of row strings.
"""
import argparse, json, os

import numpy as np
import torch

YAML = """# Tiny YOLOv8-seg for vinepilot's decoder test (widths x1/8 of v8n's yaml at scale n).
nc: 1
scales:
  t: [0.33, 0.125, 256]
backbone:
  - [-1, 1, Conv, [64, 3, 2]]
  - [-1, 1, Conv, [128, 3, 2]]
  - [-1, 1, C2f, [128, True]]
  - [-1, 1, Conv, [256, 3, 2]]
  - [-1, 1, C2f, [256, True]]
  - [-1, 1, Conv, [512, 3, 2]]
  - [-1, 1, C2f, [512, True]]
  - [-1, 1, Conv, [1024, 3, 2]]
  - [-1, 1, C2f, [1024, True]]
  - [-1, 1, SPPF, [1024, 5]]
head:
  - [-1, 1, nn.Upsample, [None, 2, "nearest"]]
  - [[-1, 6], 1, Concat, [1]]
  - [-1, 1, C2f, [512]]
  - [-1, 1, nn.Upsample, [None, 2, "nearest"]]
  - [[-1, 4], 1, Concat, [1]]
  - [-1, 1, C2f, [256]]
  - [-1, 1, Conv, [256, 3, 2]]
  - [[-1, 12], 1, Concat, [1]]
  - [-1, 1, C2f, [512]]
  - [-1, 1, Conv, [512, 3, 2]]
  - [[-1, 9], 1, Concat, [1]]
  - [-1, 1, C2f, [1024]]
  - [[15, 18, 21], 1, Segment, [nc, 32, 256]]
"""

H, W = 96, 128
CONF, IOU = 0.25, 0.45


def make_dataset(scenes, out):
    """A YOLO segmentation dataset from rendered scenes: scenes 0-159 train, 160-199 val,
    trunk polygons from the ground-truth masks' contours."""
    import cv2
    from PIL import Image
    for split, rng in (("train", range(0, 160)), ("val", range(160, 200))):
        os.makedirs(os.path.join(out, "images", split), exist_ok=True)
        os.makedirs(os.path.join(out, "labels", split), exist_ok=True)
        for i in rng:
            stem = f"scene-{i:05d}"
            img = Image.open(os.path.join(scenes, stem + ".jpg"))
            img.save(os.path.join(out, "images", split, stem + ".jpg"))
            m = (np.asarray(Image.open(os.path.join(scenes, stem + "_mask.png"))) > 0).astype(np.uint8)
            h, w = m.shape
            n, lab = cv2.connectedComponents(m)
            lines = []
            for k in range(1, n):
                cs, _ = cv2.findContours((lab == k).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
                c = max(cs, key=cv2.contourArea)
                if cv2.contourArea(c) < 12 or len(c) < 3:
                    continue
                lines.append("0 " + " ".join(f"{x / w:.5f} {y / h:.5f}" for x, y in c[:, 0, :]))
            open(os.path.join(out, "labels", split, stem + ".txt"), "w").write("\n".join(lines))
    yaml = os.path.join(out, "data.yaml")
    open(yaml, "w").write(f"path: {out}\ntrain: images/train\nval: images/val\nnames:\n  0: trunk\n")
    return yaml


def fixed_input(scenes):
    """A fixed input: a rendered scene that was not trained on (scene 250), letterboxed to H x W."""
    from PIL import Image
    img = Image.open(os.path.join(scenes, "scene-00250.jpg")).convert("RGB")
    r = min(W / img.width, H / img.height)
    nw, nh = round(img.width * r), round(img.height * r)
    x = np.full((H, W, 3), 114 / 255, np.float32)
    top, left = round((H - nh) / 2 - 0.1), round((W - nw) / 2 - 0.1)
    x[top:top + nh, left:left + nw] = np.asarray(img.resize((nw, nh), Image.BILINEAR), np.float32) / 255
    return x.transpose(2, 0, 1)[None].copy()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--scenes", default="target/synthetic-scenes",
                    help="rendered scenes (vinepilot render-scenes --seed 11); 0-199 are used")
    ap.add_argument("--work", default="target/yolo-work", help="scratch folder: dataset and training runs")
    ap.add_argument("--epochs", type=int, default=60)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    torch.manual_seed(a.seed)
    np.random.seed(a.seed)
    from ultralytics import YOLO
    from ultralytics.utils import nms, ops
    import onnxruntime as ort

    yaml_path = os.path.join(a.out, "tiny-yoloseg-t.yaml")
    open(yaml_path, "w").write(YAML)
    data = make_dataset(a.scenes, os.path.abspath(os.path.join(a.work, "data")))
    model = YOLO(yaml_path, task="segment")
    # A few epochs on rendered scenes: enough for boxes, scores and masks that mean something.
    model.train(data=data, epochs=a.epochs, imgsz=128, batch=16, workers=0, seed=a.seed,
                deterministic=True, device="cpu", project=os.path.abspath(a.work), name="train",
                exist_ok=True, plots=False, val=False, amp=False, verbose=False, mosaic=0.0)
    model = YOLO(os.path.join(os.path.abspath(a.work), "train", "weights", "last.pt"))
    x = fixed_input(a.scenes)
    path = model.export(format="onnx", imgsz=(H, W), opset=17, simplify=False, dynamic=False)
    target = os.path.join(a.out, "tiny-yoloseg.onnx")
    os.replace(path, target)

    sess = ort.InferenceSession(target, providers=["CPUExecutionProvider"])
    names = [o.name for o in sess.get_outputs()]
    o0, o1 = sess.run(names, {sess.get_inputs()[0].name: x})
    x.astype("<f4").tofile(os.path.join(a.out, "input.bin"))
    o0.astype("<f4").tofile(os.path.join(a.out, "ort_output0.bin"))
    o1.astype("<f4").tofile(os.path.join(a.out, "ort_output1.bin"))

    p = torch.from_numpy(o0)
    det = nms.non_max_suppression(p, conf_thres=CONF, iou_thres=IOU, nc=1, max_det=300)[0]  # n x (6 + 32)
    protos = torch.from_numpy(o1)[0]
    masks = ops.process_mask(protos, det[:, 6:], det[:, :4], (H, W), upsample=False)
    dets = []
    for d, m in zip(det, masks):
        dets.append({
            "box": [float(v) for v in d[:4]],
            "score": float(d[4]),
            "class": int(d[5]),
            "mask": ["".join("1" if v else "0" for v in row) for row in m.numpy()],
        })
    ref = {
        "input": [1, 3, H, W], "output0": list(o0.shape), "output1": list(o1.shape),
        "outputs": names, "conf": CONF, "iou": IOU, "detections": dets,
    }
    json.dump(ref, open(os.path.join(a.out, "reference.json"), "w"), indent=1)
    print(f"{target}: {os.path.getsize(target)} bytes; output0 {o0.shape}, output1 {o1.shape}; "
          f"{len(dets)} detections after NMS")


if __name__ == "__main__":
    main()
