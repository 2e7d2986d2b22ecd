"""Augmentations of an image `x` [3, H, W] in 0..1 and its masks `y` [C, H, W] (channel 0 the
trunk, channel 1 the post where labelled), drawn from a torch Generator `g` so that a training
run is reproducible. Geometric ones move image and masks together; masks stay 0/1. Also each
epoch's sample order (`epoch_order`), shared by both trainers.
"""
import torch
import torch.nn.functional as F


def rescale(x, y, g):
    """Random zoom 0.75-1.33 about a random centre, cropped or edge-padded back to the size:
    the same trunk seen nearer or farther."""
    h, w = x.shape[-2:]
    k = float(torch.exp((torch.rand(1, generator=g) - 0.5) * 0.575))
    nh, nw = max(8, int(round(h * k))), max(8, int(round(w * k)))
    xs = F.interpolate(x[None], size=(nh, nw), mode="bilinear", align_corners=False)[0]
    ys = (F.interpolate(y[None], size=(nh, nw), mode="bilinear", align_corners=False)[0] > 0.5).float()
    if k >= 1:
        oy = int(torch.randint(0, nh - h + 1, (1,), generator=g))
        ox = int(torch.randint(0, nw - w + 1, (1,), generator=g))
        return xs[:, oy:oy + h, ox:ox + w], ys[:, oy:oy + h, ox:ox + w]
    py, px = h - nh, w - nw
    top = int(torch.randint(0, py + 1, (1,), generator=g))
    left = int(torch.randint(0, px + 1, (1,), generator=g))
    pad = (left, px - left, top, py - top)
    return F.pad(xs[None], pad, mode="replicate")[0], F.pad(ys[None], pad, mode="replicate")[0]


def rotate(x, y, g, max_deg=12.0, fill="border"):
    """Random rotation by an angle drawn uniformly from ±max_deg degrees (a leaning trunk, a
    tilted camera). The corners are filled by edge replication (`fill="border"`) or left black,
    as background (`fill="zeros"`: the photographs' own rotated images have black corners)."""
    a = float((torch.rand(1, generator=g) * 2 - 1) * max_deg) * 3.14159265 / 180.0
    c, s_ = torch.cos(torch.tensor(a)), torch.sin(torch.tensor(a))
    theta = torch.tensor([[c, -s_, 0.0], [s_, c, 0.0]], dtype=torch.float32)[None]
    grid = F.affine_grid(theta, [1, 1, *x.shape[-2:]], align_corners=False)
    xr = F.grid_sample(x[None], grid, mode="bilinear", padding_mode=fill, align_corners=False)[0]
    yr = F.grid_sample(y[None], grid, mode="bilinear", padding_mode=fill, align_corners=False)[0]
    return xr, (yr > 0.5).float()


def photometric(x, g):
    """Saturation and hue-like channel mixing, blur or sharpening, and sensor noise."""
    grey = x.mean(0, keepdim=True)
    sat = 0.6 + 0.8 * torch.rand(1, generator=g)
    x = grey + (x - grey) * sat
    r = torch.rand(1, generator=g)
    if r < 0.2:
        k = torch.tensor([1.0, 2.0, 1.0])
        k = (k[:, None] * k[None, :]) / 16.0
        x = F.conv2d(F.pad(x[:, None], (1, 1, 1, 1), mode="replicate"), k[None, None])[:, 0]
    if torch.rand(1, generator=g) < 0.3:
        x = x + 0.03 * torch.randn(x.shape, generator=g)
    return x.clamp(0, 1)


def copy_paste(x, y, xs, ys, g):
    """Copy-paste augmentation (Ghiasi et al., CVPR 2021): the trunk pixels (mask channel 0) of
    another real training image, flipped at random and moved by up to half the width and a quarter of the
    height, are pasted over this image; the masks are joined."""
    j = int(torch.randint(0, len(xs), (1,), generator=g))
    sx, sy = xs[j], ys[j]
    if torch.rand(1, generator=g) < 0.5:
        sx, sy = sx.flip(-1), sy.flip(-1)
    h, w = x.shape[-2:]
    dx = int(torch.randint(-(w // 2), w // 2 + 1, (1,), generator=g))
    dy = int(torch.randint(-(h // 4), h // 4 + 1, (1,), generator=g))
    # The donor's image and mask moved by (dx, dy); what moves out of the frame is dropped.
    paste_img, paste_mask = torch.zeros_like(x), torch.zeros_like(y[:1])
    ys0, yd0, n_h = max(0, -dy), max(0, dy), h - abs(dy)
    xs0, xd0, n_w = max(0, -dx), max(0, dx), w - abs(dx)
    paste_mask[:, yd0:yd0 + n_h, xd0:xd0 + n_w] = sy[:1, ys0:ys0 + n_h, xs0:xs0 + n_w]
    paste_img[:, yd0:yd0 + n_h, xd0:xd0 + n_w] = sx[:, ys0:ys0 + n_h, xs0:xs0 + n_w]
    # Channel 0 is the trunk mask; a pasted trunk hides any post (channel 1) under it.
    y = y.clone()
    y[:1] = torch.maximum(y[:1], paste_mask)
    y[1:] = y[1:] * (1 - paste_mask)
    return x * (1 - paste_mask) + paste_img * paste_mask, y


def augment(x, y, g, scale=False, strong=False, rotate_deg=0.0):
    """The training augmentation of one image. `rotate_deg` > 0: on half the draws, first a
    rotation by up to ±rotate_deg degrees with black corners (`rotate`); at 0 nothing is drawn
    for it, so the draws of the rest are as without it."""
    if rotate_deg > 0 and torch.rand(1, generator=g) < 0.5:
        x, y = rotate(x, y, g, rotate_deg, fill="zeros")
    if scale and torch.rand(1, generator=g) < 0.5:
        x, y = rescale(x, y, g)
    if strong and torch.rand(1, generator=g) < 0.5:
        x, y = rotate(x, y, g)
    if strong:
        x = photometric(x, g)
    if torch.rand(1, generator=g) < 0.5:
        x, y = x.flip(-1), y.flip(-1)
    b = 0.7 + 0.6 * torch.rand(1, generator=g)
    c = 0.8 + 0.4 * torch.rand(3, 1, 1, generator=g)
    x = (x * b * c).clamp(0, 1)
    if torch.rand(1, generator=g) < 0.3:  # haze: the paper's fog
        a = 0.5 * torch.rand(1, generator=g)
        x = x * (1 - a) + a * 0.8
    return x, y


def epoch_order(n_real, n_pool, n_syn, g):
    """One epoch's shuffled sample indices into `cat([real, rendered])`: every real image
    (0 … n_real - 1) and a fresh draw of `n_syn` of the `n_pool` rendered ones."""
    syn = n_real + torch.randperm(n_pool, generator=g)[:n_syn]
    order = torch.cat([torch.arange(n_real), syn])
    return order[torch.randperm(len(order), generator=g)]
