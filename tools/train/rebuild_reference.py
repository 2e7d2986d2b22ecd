#!/usr/bin/env python3
"""PyTorch's probabilities for a saved input, from an exported model and its metrics file alone.

    python3 tools/train/rebuild_reference.py MODEL.onnx REFERENCE.bin [OUT.bin]

Rebuilds `liteseg.LiteSeg` in PyTorch with the architecture that the training run wrote
beside the model (`cut`, `stage5`, `dec`, `fuse_convs`, `subpixel` in MODEL's
`.metrics.json`; a file without `stage5` predates it and has none), from the ONNX file's
weights: the exporter folds each BatchNorm into its convolution, so here each BatchNorm
becomes the identity plus the folded bias. Runs it on REFERENCE.bin's input, prints its
largest difference from onnxruntime's output with a softmax, and with OUT.bin writes
REFERENCE.bin's input and PyTorch's probabilities there (the layout `train.py` writes).

Why: the shipped model's trainer run saved its reference output with the network in training
mode (batch statistics; `train.py` now calls `eval()` after the export), while its ONNX was the
evaluation network. This tool made the shipped `trunk-seg.reference.bin` again from the model
itself, without a second 85-minute training. Development only, like the trainer.
"""
import json, os, sys

import onnx
import onnxruntime as ort
import torch
from onnx import numpy_helper

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import liteseg  # noqa: E402

torch.manual_seed(0)
path, ref = sys.argv[1], sys.argv[2]
m = onnx.load(path)
init = {i.name: torch.tensor(numpy_helper.to_array(i).copy()) for i in m.graph.initializer}
convs = [n for n in m.graph.node if n.op_type == "Conv"]
meta_path = os.path.splitext(path)[0] + ".metrics.json"
try:
    with open(meta_path) as f:
        meta = json.load(f)
    arch = dict(cut=meta["cut"], dec=meta["dec"], fuse_convs=meta["fuse_convs"],
                subpixel=meta["subpixel"], stage5=meta.get("stage5", 0))
    print("architecture from", meta_path, arch)
    net = liteseg.LiteSeg(pretrained=False, **arch).eval()
except (OSError, ValueError, KeyError, TypeError) as e:
    sys.exit(f"{meta_path}: expected the training run's metrics file with cut (8 or 16), dec, "
             f"fuse_convs, subpixel (1, 2 or 4) and stage5 (0-3) ({e!r})")
# The convolutions and BatchNorms in forward order, from one pass: each convolution without a
# bias is followed by its own BatchNorm (checked by the channel count below). The pretrained
# blocks call their convolution through `StaticSame`, whose inner module never runs itself.
order, bns = [], []


def record(mod, i, o):
    if isinstance(mod, torch.nn.BatchNorm2d):
        bns.append(mod)
    else:
        order.append(mod.conv if isinstance(mod, liteseg.StaticSame) else mod)


hooks = [mod.register_forward_hook(record) for mod in net.modules()
         if isinstance(mod, (liteseg.StaticSame, torch.nn.BatchNorm2d))
         or (isinstance(mod, torch.nn.Conv2d) and not isinstance(mod, torch.nn.ConvTranspose2d))]
with torch.no_grad():
    net(torch.zeros(1, 3, 32, 32))
for h in hooks:
    h.remove()
assert len(order) == len(convs), (len(order), len(convs))
with torch.no_grad():
    for bn in bns:
        bn.weight.fill_(1.0); bn.bias.zero_(); bn.running_mean.zero_(); bn.running_var.fill_(1.0 - bn.eps)
    bi = 0
    for mod, node in zip(order, convs):
        w = init[node.input[1]]
        assert tuple(w.shape) == tuple(mod.weight.shape), (node.name, w.shape, mod.weight.shape)
        mod.weight.copy_(w)
        b = init[node.input[2]] if len(node.input) > 2 else None
        if mod.bias is not None:
            mod.bias.copy_(b)
        else:
            bn = bns[bi]; bi += 1
            assert bn.num_features == w.shape[0]
            bn.bias.copy_(b)
    assert bi == len(bns), (bi, len(bns))
    net.up8.up.weight.copy_(init["model.up8.up.weight"])
    if net.cut == 16:
        net.up16.up.weight.copy_(init["model.up16.up.weight"])
    net.mean.copy_(init["model.mean"]); net.std.copy_(init["model.std"])
x = liteseg.read_reference_input(ref)
with torch.no_grad():
    y = net(x)
sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
assert sess.get_outputs()[0].name == liteseg.LOGITS_OUTPUT, "expected a model that ends at its scores"
p = torch.tensor(sess.run(None, {"image": x.numpy()})[0]).softmax(1)
print("PyTorch (rebuilt) against onnxruntime + softmax: largest difference", (p - y).abs().max().item())
if len(sys.argv) > 3:
    liteseg.write_reference(sys.argv[3], x, y)
    print("wrote", sys.argv[3])
