#!/usr/bin/env python3
"""Train vinepilot's trunk segmenter and export it to ONNX.

One command, reproducible (fixed seeds, deterministic CPU kernels):

    pip install torch onnx numpy pillow      # development only; never needed by CI or users
    python3 tools/train/train.py --data ../shared/datasets/vine-trunk-thumbnails \
        --out targets/host/models

Trains on the `train` split, picks the epoch with the best IoU on `valid`, and reports the
figures on `test` (never used for training or selection). Writes:

- `trunk-seg.onnx`: input `image` [1, 3, H, W] float32 RGB in 0..1 (H, W multiples of 4),
  output `trunk` [1, 1, H/s, W/s] with s = `--out-stride` (2 or 4): trunk probability;
- `trunk-seg.reference.bin`: one saved input and the framework's output, for the tract test
  (little-endian: u32 H, u32 W, then H*W*3 input floats, then (H/s)*(W/s) output floats);
- `trunk-seg.metrics.json`: the figures for the model card.
"""
import argparse, glob, json, os, random, struct, time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image


def seed_everything(seed):
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(2)


def load_split(root, split):
    xs, ys = [], []
    for f in sorted(glob.glob(os.path.join(root, split, "*.jpg"))):
        m = f[:-4] + "_mask.png"
        if not os.path.exists(m):
            continue
        x = np.asarray(Image.open(f).convert("RGB").resize((128, 128)), dtype=np.float32) / 255.0
        y = (np.asarray(Image.open(m).convert("L").resize((128, 128), Image.NEAREST)) > 0).astype(np.float32)
        xs.append(x.transpose(2, 0, 1))
        ys.append(y[None])
    return torch.tensor(np.stack(xs)), torch.tensor(np.stack(ys))


class TrunkSeg(nn.Module):
    """Seven 3x3 convolutions (two dilated), one or two stride-2 steps: output at 1/out_stride."""

    def __init__(self, c=(16, 24, 32, 32, 32, 24), out_stride=4):
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(3, c[0], 3, 2, 1), nn.BatchNorm2d(c[0]), nn.ReLU(),
            nn.Conv2d(c[0], c[1], 3, 1, 1), nn.BatchNorm2d(c[1]), nn.ReLU(),
            nn.Conv2d(c[1], c[2], 3, out_stride // 2, 1), nn.BatchNorm2d(c[2]), nn.ReLU(),
            nn.Conv2d(c[2], c[3], 3, 1, 2, dilation=2), nn.BatchNorm2d(c[3]), nn.ReLU(),
            nn.Conv2d(c[3], c[4], 3, 1, 4, dilation=4), nn.BatchNorm2d(c[4]), nn.ReLU(),
            nn.Conv2d(c[4], c[5], 3, 1, 1), nn.BatchNorm2d(c[5]), nn.ReLU(),
            nn.Conv2d(c[5], 1, 3, 1, 1),
        )

    def forward(self, x):
        return torch.sigmoid(self.net(x))


def augment(x, y, g):
    if torch.rand(1, generator=g) < 0.5:
        x, y = x.flip(-1), y.flip(-1)
    b = 0.7 + 0.6 * torch.rand(1, generator=g)
    c = 0.8 + 0.4 * torch.rand(3, 1, 1, generator=g)
    x = (x * b * c).clamp(0, 1)
    if torch.rand(1, generator=g) < 0.3:  # haze: the paper's fog
        a = 0.5 * torch.rand(1, generator=g)
        x = x * (1 - a) + a * 0.8
    return x, y


def metrics(model, xs, ys):
    model.eval()
    with torch.no_grad():
        p = model(xs)
        p = F.interpolate(p, size=ys.shape[-2:], mode="bilinear", align_corners=False) > 0.5
    t = ys > 0.5
    tp = (p & t).sum().item()
    fp = (p & ~t).sum().item()
    fn = (~p & t).sum().item()
    return {"iou": tp / max(tp + fp + fn, 1), "precision": tp / max(tp + fp, 1), "recall": tp / max(tp + fn, 1)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="dataset folder with train/ valid/ test/")
    ap.add_argument("--out", required=True, help="output folder for the ONNX model and metrics")
    ap.add_argument("--epochs", type=int, default=60)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--width", type=float, default=1.0, help="channel multiplier")
    ap.add_argument("--out-stride", type=int, default=4, choices=[2, 4], help="output resolution divisor")
    a = ap.parse_args()
    seed_everything(a.seed)
    xtr, ytr = load_split(a.data, "train")
    xva, yva = load_split(a.data, "valid")
    xte, yte = load_split(a.data, "test")
    print(f"train {len(xtr)}, valid {len(xva)}, test {len(xte)} images")
    model = TrunkSeg(tuple(max(4, int(round(c * a.width))) for c in (16, 24, 32, 32, 32, 24)), a.out_stride)
    params = sum(p.numel() for p in model.parameters())
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, a.epochs)
    g = torch.Generator().manual_seed(a.seed)
    best, best_state, t0 = -1.0, None, time.time()
    pos = ytr.mean().item()
    for ep in range(a.epochs):
        model.train()
        perm = torch.randperm(len(xtr), generator=g)
        for i in range(0, len(perm), 16):
            idx = perm[i : i + 16]
            bx, by = zip(*(augment(xtr[j], ytr[j], g) for j in idx))
            bx, by = torch.stack(bx), torch.stack(by)
            p = model(bx)
            t = F.avg_pool2d(by, a.out_stride)  # the target at the output's resolution
            w = torch.where(t > 0.5, (1 - pos) / pos, 1.0) ** 0.5
            bce = F.binary_cross_entropy(p, t, weight=w)
            inter = (p * t).sum()
            dice = 1 - (2 * inter + 1) / (p.sum() + t.sum() + 1)
            loss = bce + dice
            opt.zero_grad()
            loss.backward()
            opt.step()
        sched.step()
        m = metrics(model, xva, yva)
        if m["iou"] > best:
            best, best_state = m["iou"], {k: v.clone() for k, v in model.state_dict().items()}
        print(f"epoch {ep + 1:3d}  valid IoU {m['iou']:.3f}  ({time.time() - t0:.0f} s)")
    model.load_state_dict(best_state)
    te = metrics(model, xte, yte)
    va = metrics(model, xva, yva)
    print(f"best valid IoU {va['iou']:.3f}; test IoU {te['iou']:.3f} precision {te['precision']:.3f} recall {te['recall']:.3f}")
    os.makedirs(a.out, exist_ok=True)
    model.eval()
    onnx_path = os.path.join(a.out, "trunk-seg.onnx")
    dummy = torch.zeros(1, 3, 128, 128)
    torch.onnx.export(model, dummy, onnx_path, input_names=["image"], output_names=["trunk"], opset_version=17,
                      dynamic_axes=None, dynamo=False)
    with torch.no_grad():
        x = xte[:1]
        y = model(x)
    with open(os.path.join(a.out, "trunk-seg.reference.bin"), "wb") as f:
        f.write(struct.pack("<II", 128, 128))  # then input, then output at 128/out_stride
        f.write(x.numpy().astype("<f4").tobytes())
        f.write(y.numpy().astype("<f4").tobytes())
    out = {"params": params, "epochs": a.epochs, "seed": a.seed, "width": a.width, "out_stride": a.out_stride, "train_seconds": round(time.time() - t0, 1),
           "valid": va, "test": te, "onnx_bytes": os.path.getsize(onnx_path), "input": [1, 3, 128, 128]}
    json.dump(out, open(os.path.join(a.out, "trunk-seg.metrics.json"), "w"), indent=2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
