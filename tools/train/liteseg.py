"""The three-class segmenter: EfficientNet-Lite0's pretrained stem and first blocks, cut at
stride 16 (or 8), and a light U-Net decoder to stride 4; the head scores `subpixel` x `subpixel`
sub-cells of each stride-4 cell (laid out by a pixel shuffle), so the output is at stride
s = 4 / `subpixel`.

Classes: 0 background, 1 trunk, 2 post. `LiteSeg` gives [1, 3, H/s, W/s], s = 4 / `subpixel`
(1, 2 or 4): the softmax probabilities (written out element-wise: see `LiteSeg.forward`); the
exported graph (`Logits`) ends at the scores before the softmax, output `logits`. Input
`image` [1, 3, H, W], RGB float32 in 0..1, H and W multiples of 16 (8 for a stride-8 cut); the
Lite input scaling, (x·255 − 127)/128, is inside the graph.

The backbone's convolutions were trained with TensorFlow "same" padding; here each has a fixed
symmetric padding of k//2 inside the convolution (see `StaticSame`), so the exported graph has
no shape arithmetic and no separate pad operators.
"""
import struct

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

import backbone


class StaticSame(nn.Module):
    """A pretrained "same" convolution with a fixed symmetric padding of k//2, inside the
    convolution (no separate pad in the graph: tract then runs it in place). For stride 1 that
    is exactly TensorFlow's "same"; for stride 2 on even sizes TensorFlow pads (k−2)//2 before
    and the rest after, so the taps here sit half a pixel earlier: the output has the same size,
    and fine-tuning absorbs the shift."""

    def __init__(self, conv):
        super().__init__()
        self.conv = conv
        self.pad = conv.weight.shape[-1] // 2

    def forward(self, x):
        c = self.conv
        return F.conv2d(x, c.weight, c.bias, c.stride, self.pad, 1, c.groups)


def staticise(module):
    """Replaces every SameConv inside `module` with a StaticSame wrapping it (same weights)."""
    for name, child in module.named_children():
        if isinstance(child, backbone.SameConv):
            setattr(module, name, StaticSame(child))
        else:
            staticise(child)


class Up2(nn.Module):
    """×2 upsampling as a depthwise transposed convolution (2×2, stride 2), started as nearest
    neighbour (every weight 1) and learnt from there. tract runs it far faster than a Resize
    operator (measured: a nearest Resize at stride 2 cost about 8 ms at 192×144)."""

    def __init__(self, c):
        super().__init__()
        self.up = nn.ConvTranspose2d(c, c, 2, 2, groups=c, bias=False)
        nn.init.ones_(self.up.weight)

    def forward(self, x):
        return self.up(x)


def cbr(cin, cout, k=3):
    return nn.Sequential(nn.Conv2d(cin, cout, k, 1, k // 2, bias=False), nn.BatchNorm2d(cout), nn.ReLU())


def arch_error(cut, stage5):
    """Why `cut` and `stage5` do not make a LiteSeg (one line), or None when they do."""
    if cut not in (8, 16) or not 0 <= stage5 <= 3 or (stage5 and cut != 16):
        return (f"expected cut 8 or 16 and stage5 0-3 (blocks 8-10 kept after block 7), nonzero "
                f"only with cut 16; got cut={cut}, stage5={stage5}")
    return None


class LiteSeg(nn.Module):
    """Pretrained encoder to stride `cut` (8: blocks 0–4, 40 channels; 16: blocks 0–7, 80
    channels; 16 with `stage5` = n: blocks 0–(7 + n), adding the first n of the three blocks
    of EfficientNet's fifth stage, 112 channels, which stays at stride 16: depth and context
    at no cost in resolution); decoder: the deepest map reduced to `dec` channels, upsampled
    and joined with the stride-8 map (cut 16 only) and the stride-4 map (24 channels), then
    `fuse_convs` 3×3 convolutions and a 1×1 head: three classes for each of the `subpixel`²
    sub-cells of a stride-4 cell."""

    def __init__(self, cut=8, dec=32, pretrained=True, fuse_convs=1, subpixel=1, stage5=0):
        super().__init__()
        problem = arch_error(cut, stage5)
        if problem:
            raise ValueError(problem)
        full = backbone.EfficientNetLite0()
        if pretrained:
            backbone.load_pretrained(full)
        self.stem = nn.Sequential(full._conv_stem, full._bn0)
        last = {8: 5, 16: 8}[cut] + stage5
        self.blocks = nn.ModuleList(full._blocks[:last])
        staticise(self)
        self.cut = cut
        # The deepest map's channels: the last kept block's output (40, 80 or 112).
        self.reduce = cbr(self.blocks[-1]._bn2.num_features, dec, 1)
        self.up8 = Up2(dec)
        if cut == 16:
            self.up16 = Up2(dec)
            self.mid = cbr(dec + 40, dec)
        self.fuse = nn.Sequential(cbr(dec + 24, dec), *[cbr(dec, dec) for _ in range(fuse_convs - 1)])
        # subpixel s > 1: the 1x1 head gives each stride-4 cell's s x s sub-cells their own
        # three scores, laid out by a pixel shuffle (ONNX DepthToSpace), so the output is at
        # stride 4/s with borders learnt rather than interpolated.
        self.head = nn.Conv2d(dec, 3 * subpixel * subpixel, 1)
        self.subpixel = subpixel
        self.register_buffer("mean", backbone.MEAN.clone())
        self.register_buffer("std", backbone.STD.clone())

    def encoder_parameters(self):
        return list(self.stem.parameters()) + list(self.blocks.parameters())

    def forward_logits(self, x):
        x = (x - self.mean) / self.std
        x = F.relu6(self.stem(x))
        feats = {}
        for i, b in enumerate(self.blocks):
            x = b(x)
            if i == 2:
                feats[4] = x
            if i == 4:
                feats[8] = x
        y = self.reduce(x)
        if self.cut == 16:
            y = self.mid(torch.cat([self.up16(y), feats[8]], 1))
        y = self.fuse(torch.cat([self.up8(y), feats[4]], 1))
        y = self.head(y)
        return F.pixel_shuffle(y, self.subpixel) if self.subpixel > 1 else y

    def forward(self, x):
        # The probabilities, for training (the export, `Logits`, ends before them). Written out
        # as when they were the exported output (an ONNX Softmax ran far slower in tract:
        # docs/performance.md), so that the training command keeps its bits.
        y = self.forward_logits(x)
        e = torch.exp(y - y.max(1, keepdim=True)[0])
        return e / e.sum(1, keepdim=True)


LOGITS_OUTPUT = "logits"
"""The ONNX output name of an exported graph that ends at the scores (vinepilot's
`onnx::LOGITS_OUTPUT`): its reader takes the softmax."""


def read_reference_input(path):
    """The input `x` [1, 3, H, W] of a reference file that `write_reference` wrote."""
    with open(path, "rb") as f:
        b = f.read()
    h, w = struct.unpack("<II", b[:8])
    return torch.tensor(np.frombuffer(b[8:8 + 12 * h * w], "<f4").reshape(1, 3, h, w).copy())


def write_reference(path, x, probs):
    """The tract test's reference file: u32 H, u32 W (little-endian), then the input `x`
    [1, 3, H, W] and the probabilities `probs`, as little-endian float32."""
    with open(path, "wb") as f:
        f.write(struct.pack("<II", x.shape[2], x.shape[3]))
        f.write(x.numpy().astype("<f4").tobytes())
        f.write(probs.numpy().astype("<f4").tobytes())


class Logits(nn.Module):
    """The exported graph: `model`'s scores before the softmax (ONNX output `LOGITS_OUTPUT`). vinepilot
    takes the softmax itself: inside the graph it was tract's slowest step (at 192x144 with a
    full-resolution output, about 5.7 ms of a 15.5 ms network; docs/performance.md)."""

    def __init__(self, model):
        super().__init__()
        self.model = model

    def forward(self, x):
        return self.model.forward_logits(x)
