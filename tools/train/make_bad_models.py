#!/usr/bin/env python3
"""Make the ONNX fixtures for the "model that does not fit" tests (`targets/host/tests/detect.rs`
and `yolo.rs`).

    pip install torch onnx                    # development only
    python3 tools/train/make_bad_models.py --out targets/host/tests/fixtures/bad-models

Each is a valid, loadable ONNX model (opset 17, a few hundred bytes) that is not a trunk
segmenter or a YOLOv8-seg export:
- `gray-input.onnx`: input [1, 1, H, W] (one channel, not RGB);
- `two-channel-output.onnx`: input [1, 3, H, W], output [1, 2, H/4, W/4] (neither one trunk map
  nor the three classes);
- `two-outputs.onnx`: one input, two outputs (a segmenter has one);
- `eighth-res-output.onnx`: output at 1/8 of the input's resolution [1, 1, H/8, W/8] (stride 8,
  not 1, 2 or 4; full resolution was a bad model until the shipped model's head reached it);
- `logits-softmax.onnx`: output [1, 3, H/4, W/4] named `logits` (scores before the softmax)
  that ends in a softmax, so vinepilot would take the softmax twice.

Each case is built after its own `torch.manual_seed(1)`, so its weights do not depend on the
cases before it (a fixture once stopped reproducing when a case before it was replaced); with
torch 2.15.0 (the version the fixtures record) the script writes the committed bytes.
"""
import argparse, os

import torch
import torch.nn as nn


class Two(nn.Module):
    def __init__(self):
        super().__init__()
        self.a = nn.Conv2d(3, 1, 3, 4, 1)
        self.b = nn.Conv2d(3, 1, 3, 4, 1)

    def forward(self, x):
        return self.a(x), self.b(x)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    cases = {
        "gray-input.onnx": (lambda: nn.Conv2d(1, 1, 3, 4, 1), (1, 1, 32, 32), ["trunk"]),
        "two-channel-output.onnx": (lambda: nn.Conv2d(3, 2, 3, 4, 1), (1, 3, 32, 32), ["trunk"]),
        "two-outputs.onnx": (Two, (1, 3, 32, 32), ["a", "b"]),
        "eighth-res-output.onnx": (lambda: nn.Conv2d(3, 1, 3, 8, 1), (1, 3, 32, 32), ["trunk"]),
        "logits-softmax.onnx": (lambda: nn.Sequential(nn.Conv2d(3, 3, 3, 4, 1), nn.Softmax(1)),
                                (1, 3, 32, 32), ["logits"]),
    }
    for name, (make, shape, outs) in cases.items():
        torch.manual_seed(1)
        path = os.path.join(a.out, name)
        torch.onnx.export(make().eval(), torch.zeros(shape), path, input_names=["image"], output_names=outs,
                          opset_version=17, dynamic_axes={"image": {2: "h", 3: "w"}}, dynamo=False)
        print(path, os.path.getsize(path), "bytes")


if __name__ == "__main__":
    main()
