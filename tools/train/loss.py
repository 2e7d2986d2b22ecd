"""The training loss of the three-class trunk model (`train.py`): the trunk probability against
its mask for every image, the post probability against its mask for the rendered images (the
only ones whose posts are labelled), and the per-pixel weights that say what a mistake costs.

The paper's grapevine identification (Sec. III-B) trained a Mask R-CNN instance segmenter on
hand-annotated masks; this is the loss of the semantic segmenter that replaces it
(docs/perception.md).
"""
import numpy as np
import torch
import torch.nn.functional as F
from scipy import ndimage

# A post piece's weight grows at most this much over `post_weight` (`post_size_weights`).
SMALL_POST_MAX_BOOST = 4.0


def post_size_weights(posts, small_area_px):
    """Per-pixel factors [B, H, W] for post masks `posts` [B, H, W] (0/1): a pixel of a post
    piece (8-connected, within the crop) of area A < `small_area_px` pixels gets
    sqrt(small_area_px / A), capped at SMALL_POST_MAX_BOOST; every other pixel 1. A far post
    is a few pixels wide and so adds little to a loss summed over pixels, though it makes a
    false waypoint as surely as a near one. `small_area_px` > 0."""
    out = torch.ones_like(posts)
    for i, m in enumerate(posts.numpy() > 0.5):
        lab, n = ndimage.label(m, structure=np.ones((3, 3)))
        if n == 0:
            continue
        area = np.bincount(lab.ravel())
        boost = np.clip(np.sqrt(small_area_px / np.maximum(area, 1)), 1.0, SMALL_POST_MAX_BOOST)
        boost[0] = 1.0  # not a post
        out[i] = torch.from_numpy(boost[lab].astype(np.float32))
    return out


def loss_fn(prob, y, labelled, pos_weight, post_weight, small_post_px=0):
    """Weighted BCE + Dice on the trunk probability for every image (a labelled post pixel
    weighs `post_weight` as not-trunk, times its `post_size_weights` factor if
    `small_post_px` > 0: posts look like trunks, and the cost of taking one for a trunk is a
    false waypoint); BCE on the post probability for the images whose posts are labelled
    (rendered ones)."""
    k = y.shape[-1] // prob.shape[-1]
    assert y.shape[-1] == k * prob.shape[-1] and y.shape[-2] == k * prob.shape[-2], "output stride"
    t = F.avg_pool2d(y, k)  # targets at the output's resolution
    pt, pp = prob[:, 1], prob[:, 2]
    tt, tp = t[:, 0], t[:, 1]
    if small_post_px <= 0:
        pw = post_weight
    else:  # the mean boost of the post pixels of each output pixel (read where tp > 0.25)
        boost = post_size_weights(y[:, 1], small_post_px)
        pw = post_weight * F.avg_pool2d((boost * y[:, 1])[:, None], k)[:, 0] / tp.clamp_min(1e-6)
    w = torch.where(tt > 0.5, pos_weight, torch.where(tp > 0.25, pw, 1.0))
    bce = F.binary_cross_entropy(pt.clamp(1e-6, 1 - 1e-6), tt, weight=w)
    dice = 1 - (2 * (pt * tt).sum() + 1) / (pt.sum() + tt.sum() + 1)
    loss = bce + dice
    if labelled.any():
        m = labelled.float()[:, None, None]
        wp = torch.where(tp > 0.5, 3.0, 1.0) * m
        post_bce = F.binary_cross_entropy(pp.clamp(1e-6, 1 - 1e-6), tp, weight=wp, reduction="sum")
        loss = loss + post_bce / m.expand_as(tp).sum().clamp_min(1)
    return loss
