#!/usr/bin/env python3
"""Train vinepilot's trunk segmenter and export it to ONNX.

One command, reproducible (fixed seeds, deterministic CPU kernels):

    pip install torch onnx numpy pillow      # development only; never needed by CI or users
    python3 tools/train/train.py --data ../shared/datasets/vine-trunk-thumbnails \
        --out targets/perception/models

(the shipped model's exact options are in `targets/perception/models/README.md`, the model card).

Trains on the real `train` split plus synthetic vineyard scenes rendered by vinepilot's own
renderer (`vinepilot render-scenes --kind lab`: posts, wires, drip pipe, canopy, cast shadows,
fog, motion blur, exposure changes; made on first use with `cargo run`, seed 11, into
`--synthetic`), picks
the epoch with the best IoU on the real `valid` split, and reports the figures on `test` (never
used for training or selection). With `--fit-on train+valid` it trains the variant chosen that
way again on `train` + `valid` and keeps the last epoch (the shipped model). Writes:

- `trunk-seg.onnx`: input `image` [1, 3, H, W] float32 RGB in 0..1 (H, W multiples of 4),
  output `trunk` [1, 1, H/s, W/s] with s = `--out-stride` (2 or 4): trunk probability;
- `trunk-seg.reference.bin`: one saved input and the framework's output, for the tract test
  (little-endian: u32 H, u32 W, then H*W*3 input floats, then (H/s)*(W/s) output floats);
- `trunk-seg.metrics.json`: the figures for the model card.
"""
import argparse, glob, json, os, random, struct, subprocess, time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image

from augment import augment, copy_paste, epoch_order


def seed_everything(seed, threads=2):
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(threads)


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


def render_scenes(folder, count, seed):
    """Renders the synthetic scenes with vinepilot (cargo) unless they are there already."""
    if len(glob.glob(os.path.join(folder, "scene-*_mask.png"))) >= count:
        return
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    # --force: the folder is this script's own cache (a cache from before vinepilot marked its
    # output folders has no mark).
    cmd = ["cargo", "run", "--quiet", "-p", "vinepilot", "--", "render-scenes", "--out", folder,
           "--count", str(count), "--seed", str(seed), "--kind", "lab", "--force"]
    print("rendering synthetic scenes:", " ".join(cmd))
    subprocess.run(cmd, cwd=root, check=True)


def load_synthetic(folder, count, rng):
    """128x128 crops of the rendered scenes: one centred on a trunk (if any), one at random."""
    xs, ys = [], []
    for i in range(count):
        stem = os.path.join(folder, f"scene-{i:05d}")
        x = np.asarray(Image.open(stem + ".jpg").convert("RGB"), dtype=np.float32) / 255.0
        y = (np.asarray(Image.open(stem + "_mask.png").convert("L")) > 0).astype(np.float32)
        h, w = y.shape
        cols = np.nonzero(y.any(axis=0))[0]
        starts = [int(rng.integers(0, w - 127))]
        if len(cols):
            c = int(cols[rng.integers(0, len(cols))])
            starts.append(int(np.clip(c - 64, 0, w - 128)))
        for x0 in starts:
            y0 = int(rng.integers(0, h - 127)) if h > 128 else 0
            cx, cy = x[y0:y0 + 128, x0:x0 + 128], y[y0:y0 + 128, x0:x0 + 128]
            if cx.shape[:2] != (128, 128):
                continue
            xs.append(cx.transpose(2, 0, 1))
            ys.append(cy[None])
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


class TrunkSegSkip(nn.Module):
    """The same encoder, and a decoder that upsamples the 1/4 features to 1/2 and joins the 1/2
    features (a U-Net skip), for the thin trunk borders: output at 1/2 resolution."""

    def __init__(self, c=(16, 24, 32, 32, 32, 24)):
        super().__init__()
        block = lambda i, o, s=1, d=1: [nn.Conv2d(i, o, 3, s, d, dilation=d), nn.BatchNorm2d(o), nn.ReLU()]
        self.enc_half = nn.Sequential(*block(3, c[0], 2), *block(c[0], c[1]))
        self.quarter = nn.Sequential(*block(c[1], c[2], 2), *block(c[2], c[3], 1, 2), *block(c[3], c[4], 1, 4),
                                     *block(c[4], c[5]))
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        self.out = nn.Sequential(*block(c[5] + c[1], c[5]), nn.Conv2d(c[5], 1, 3, 1, 1))

    def forward(self, x):
        h = self.enc_half(x)
        q = self.quarter(h)
        return torch.sigmoid(self.out(torch.cat([self.up(q), h], 1)))


def lovasz_loss(p, t):
    """The Lovasz extension of the trunk class's Jaccard loss on probabilities (Berman et al.,
    CVPR 2018), averaged over the images of the batch: a direct surrogate of the IoU that
    `seg-eval` reports."""
    losses = []
    for pi, ti in zip(p.flatten(1), t.flatten(1)):
        err = (ti - pi).abs()
        err_sorted, order = torch.sort(err, descending=True)
        gt = ti[order]
        gts = gt.sum()
        inter = gts - gt.cumsum(0)
        union = gts + (1 - gt).cumsum(0)
        jac = 1 - inter / union
        grad = torch.cat([jac[:1], jac[1:] - jac[:-1]])
        losses.append(torch.dot(err_sorted, grad))
    return torch.stack(losses).mean()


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
    ap.add_argument("--skip", action="store_true", help="decoder with a skip connection (output at 1/2)")
    ap.add_argument("--scale-aug", action="store_true", help="random zoom 0.75-1.33 on half the images")
    ap.add_argument("--synthetic", default="target/synthetic-scenes", help="folder of rendered scenes")
    ap.add_argument("--synthetic-count", type=int, default=800, help="rendered scenes to train on (0 = none)")
    ap.add_argument("--synthetic-share", type=float, default=0.5, help="share of each epoch's images that are synthetic")
    ap.add_argument("--strong-aug", action="store_true",
                    help="also random rotation (up to 12 degrees), saturation, blur and sensor noise")
    ap.add_argument("--ema", type=float, default=0.0,
                    help="keep an exponential moving average of the weights with this decay (e.g. 0.99) and "
                         "evaluate and export it (0 = off)")
    ap.add_argument("--fit-on", default="train", choices=["train", "train+valid"],
                    help="real splits to train on. `train`: keep the epoch with the best valid IoU (use it to "
                         "choose a variant). `train+valid`: the final refit of a variant chosen that way; no "
                         "selection, the last epoch is kept, and the valid figures are no longer held out")
    ap.add_argument("--loss-res", default="output", choices=["output", "full"],
                    help="where the loss is taken: `output` = at the network's resolution against the "
                         "mask averaged down to it; `full` = on the probabilities scaled back bilinearly to "
                         "the image (what seg-eval thresholds) against the full-resolution mask")
    ap.add_argument("--copy-paste", type=float, default=0.0,
                    help="share of training images (0..1) that get the trunks of another real training "
                         "image pasted in (copy-paste augmentation; 0 = off)")
    ap.add_argument("--lovasz", action="store_true",
                    help="BCE + Lovasz IoU loss instead of BCE + Dice")
    ap.add_argument("--threads", type=int, default=2,
                    help="CPU threads for PyTorch (the shipped model was trained with 1, see the model "
                         "card; another count may change the last bits of the result)")
    a = ap.parse_args()
    if not 0.0 <= a.copy_paste <= 1.0:
        ap.error(f"--copy-paste is a share of the images, 0..1 (got {a.copy_paste})")
    if a.threads < 1:
        ap.error(f"--threads must be at least 1 (got {a.threads})")
    seed_everything(a.seed, a.threads)
    xtr, ytr = load_split(a.data, "train")
    xva, yva = load_split(a.data, "valid")
    xte, yte = load_split(a.data, "test")
    print(f"train {len(xtr)}, valid {len(xva)}, test {len(xte)} images")
    refit = a.fit_on == "train+valid"
    if refit:
        xtr, ytr = torch.cat([xtr, xva]), torch.cat([ytr, yva])
        print(f"final refit on train + valid: {len(xtr)} real images, last epoch kept")
    if a.synthetic_count > 0:
        render_scenes(a.synthetic, a.synthetic_count, 11)
        xsy, ysy = load_synthetic(a.synthetic, a.synthetic_count, np.random.default_rng(a.seed))
        print(f"synthetic: {len(xsy)} crops of {a.synthetic_count} rendered scenes")
    else:
        xsy, ysy = xtr[:0], ytr[:0]
    widths = tuple(max(4, int(round(c * a.width))) for c in (16, 24, 32, 32, 32, 24))
    if a.skip:
        a.out_stride = 2
        model = TrunkSegSkip(widths)
    else:
        model = TrunkSeg(widths, a.out_stride)
    params = sum(p.numel() for p in model.parameters())
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, a.epochs)
    g = torch.Generator().manual_seed(a.seed)
    best, best_state, t0 = -1.0, None, time.time()
    ema = {k: v.clone() for k, v in model.state_dict().items()} if a.ema > 0 else None
    pos = ytr.mean().item()
    n_syn = min(len(xsy), int(round(len(xtr) * a.synthetic_share / max(1e-9, 1 - a.synthetic_share))))
    xall, yall = torch.cat([xtr, xsy]), torch.cat([ytr, ysy])
    for ep in range(a.epochs):
        model.train()
        # Each epoch: every real image, and a fresh draw of n_syn synthetic crops.
        perm = epoch_order(len(xtr), len(xsy), n_syn, g)
        for i in range(0, len(perm), 16):
            idx = perm[i : i + 16]
            pairs = ((xall[j], yall[j]) for j in idx)
            if a.copy_paste > 0:
                pairs = [copy_paste(x, y, xtr, ytr, g) if torch.rand(1, generator=g) < a.copy_paste else (x, y)
                         for x, y in pairs]
            bx, by = zip(*(augment(x, y, g, a.scale_aug, a.strong_aug) for x, y in pairs))
            bx, by = torch.stack(bx), torch.stack(by)
            p = model(bx)
            if a.loss_res == "full":
                # The loss on what seg-eval and the detector threshold: the probabilities scaled
                # back bilinearly to the image, against the full-resolution mask.
                p = F.interpolate(p, size=by.shape[-2:], mode="bilinear", align_corners=False)
                t = by
            else:
                t = F.avg_pool2d(by, a.out_stride)  # the target at the output's resolution
            w = torch.where(t > 0.5, (1 - pos) / pos, 1.0) ** 0.5
            bce = F.binary_cross_entropy(p, t, weight=w)
            if a.lovasz:
                loss = bce + lovasz_loss(p, t)
            else:
                dice = 1 - (2 * (p * t).sum() + 1) / (p.sum() + t.sum() + 1)
                loss = bce + dice
            opt.zero_grad()
            loss.backward()
            opt.step()
            if ema is not None:
                with torch.no_grad():
                    for k, v in model.state_dict().items():
                        if v.dtype.is_floating_point:
                            ema[k].mul_(a.ema).add_(v, alpha=1 - a.ema)
                        else:
                            ema[k].copy_(v)
        sched.step()
        if ema is not None:
            live = {k: v.clone() for k, v in model.state_dict().items()}
            model.load_state_dict(ema)
        m = metrics(model, xva, yva)
        if refit or m["iou"] > best:
            best, best_state = m["iou"], {k: v.clone() for k, v in model.state_dict().items()}
        if ema is not None:
            model.load_state_dict(live)
        seen = " (seen in training)" if refit else ""
        print(f"epoch {ep + 1:3d}  valid IoU {m['iou']:.3f}{seen}  ({time.time() - t0:.0f} s)")
    model.load_state_dict(best_state)
    te = metrics(model, xte, yte)
    va = metrics(model, xva, yva)
    kept = "last epoch, valid seen in training" if refit else "best valid"
    print(f"kept ({kept}): valid IoU {va['iou']:.3f}; test IoU {te['iou']:.3f} precision {te['precision']:.3f} recall {te['recall']:.3f}")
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
    out = {"params": params, "epochs": a.epochs, "seed": a.seed, "width": a.width, "out_stride": a.out_stride,
           "skip": a.skip, "scale_aug": a.scale_aug, "strong_aug": a.strong_aug, "ema": a.ema, "loss_res": a.loss_res, "lovasz": a.lovasz, "copy_paste": a.copy_paste, "synthetic_scenes": a.synthetic_count, "synthetic_crops_per_epoch": n_syn,
           "fit_on": a.fit_on, "kept_epoch": "last" if refit else "best valid",
           "train_seconds": round(time.time() - t0, 1),
           "valid": va, "test": te, "onnx_bytes": os.path.getsize(onnx_path), "input": [1, 3, 128, 128]}
    json.dump(out, open(os.path.join(a.out, "trunk-seg.metrics.json"), "w"), indent=2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
