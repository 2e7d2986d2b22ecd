"""The training data of the trunk model (`train.py`): the real photographs of a split, the
scene sets that vinepilot renders (drawn on first use and checked against the current renderer
before a cache is trusted), and the 128x128 crops taken from them. Images are RGB float32 in
0..1 [N, 3, H, W]; masks [N, 2, H, W] are the trunk and the post (all 0 in the photographs,
whose posts are unlabelled).
"""
import fcntl, filecmp, glob, json, os, shutil, subprocess, tempfile

import numpy as np
import torch
from PIL import Image

SIZE = 128
TRAIN_SEED, SELECT_SEED, HELDOUT_SEED, SPARSE_SEED, LOOKALIKE_SEED = 11, 12, 9001, 13, 14


def read_masks(stem, size=None):
    """(trunk, post) 0/1 float masks of `stem`; post is None where the set has no post mask."""
    def one(path):
        im = Image.open(path).convert("L")
        if size:
            im = im.resize(size, Image.NEAREST)
        return (np.asarray(im) > 0).astype(np.float32)
    post = stem + "_post.png"
    return one(stem + "_mask.png"), (one(post) if os.path.exists(post) else None)


def load_real(root, split):
    """The split's photographs at 128x128: images [N, 3, H, W] and masks [N, 2, H, W] (trunk;
    post, all 0: the photographs' posts are unlabelled)."""
    xs, ys = [], []
    for f in sorted(glob.glob(os.path.join(root, split, "*.jpg"))):
        if not os.path.exists(f[:-4] + "_mask.png"):
            continue
        x = np.asarray(Image.open(f).convert("RGB").resize((SIZE, SIZE)), dtype=np.float32) / 255.0
        t, _ = read_masks(f[:-4], (SIZE, SIZE))
        xs.append(x.transpose(2, 0, 1))
        ys.append(np.stack([t, np.zeros_like(t)]))
    return torch.tensor(np.stack(xs)), torch.tensor(np.stack(ys))


PROBE_SCENES = 8  # the first scenes of a cached set drawn again to check it


def same_bytes(a, b):
    """True if both files exist and hold the same bytes."""
    try:
        return filecmp.cmp(a, b, shallow=False)
    except OSError:
        return False


def render_scenes(folder, count, seed, width, sparse_share=0.0, lookalike_share=0.0):
    """Renders a scene set with vinepilot (cargo) unless the folder already holds it as the
    current renderer draws it. The cache is trusted only if its stamp (`render-args.json`)
    names the same options and a fresh render of its first PROBE_SCENES scenes (into a
    temporary folder) equals the cached ones byte for byte; scene N depends only on the seed,
    N and the options, never on the count. A stale set is deleted and drawn again, a short
    one completed; the reason is printed. `FOLDER.lock` keeps two runs from checking or
    drawing one set at the same time (runs that need different counts of one set should
    still use their own `--scenes`: the longer run completes the set while the other reads it).
    So every run builds vinepilot (`cargo run --release`), even with a good cache."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    opts = ["--seed", str(seed), "--width", str(width), "--kind", "field",
            "--sparse-share", str(sparse_share)]
    if lookalike_share > 0:  # only then, so the stamps of the sets drawn before it still hold
        opts += ["--lookalike-share", str(lookalike_share)]

    def render(out, n):
        # --force: the folder is this script's own cache.
        cmd = ["cargo", "run", "--release", "--quiet", "-p", "vinepilot", "--", "render-scenes",
               "--out", out, "--count", str(n)] + opts + ["--force"]
        print("rendering:", " ".join(cmd), flush=True)
        subprocess.run(cmd, cwd=root, check=True)

    stamp = os.path.join(folder, "render-args.json")

    def stale(have):
        """Why the cached set (`have` scenes) is not the current renderer's (None: it is, as far
        as it goes)."""
        try:
            with open(stamp) as f:
                named = json.load(f)
        except FileNotFoundError:
            return "no stamp " + stamp
        except (OSError, ValueError):
            return "an unreadable stamp " + stamp
        if named != opts:
            return "its stamp names other options: %s" % named
        if have == 0:
            return "no scenes"
        n = min(count, PROBE_SCENES, have)
        with tempfile.TemporaryDirectory(prefix="probe-", dir=os.path.dirname(folder)) as probe:
            render(probe, n)
            for i in range(n):
                # The files of a scene, as `vinepilot_sim::scenes::file_names` names them.
                for suffix in (".jpg", "_mask.png", "_post.png", "_depth.png"):
                    name = f"scene-{i:05d}{suffix}"
                    if not same_bytes(os.path.join(probe, name), os.path.join(folder, name)):
                        return "the current renderer draws %s differently" % name
        return None

    os.makedirs(os.path.dirname(folder), exist_ok=True)
    with open(folder.rstrip("/") + ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        have = len(glob.glob(os.path.join(folder, "scene-*_post.png")))
        reason = stale(have)
        if reason is not None:
            print(f"scene cache {folder}: drawing it again ({reason})", flush=True)
            shutil.rmtree(folder, ignore_errors=True)  # no scene of another renderer is left
        elif have < count:
            print(f"scene cache {folder}: completing it to {count} scenes", flush=True)
        else:
            return
        render(folder, count)
        with open(stamp + ".tmp", "w") as f:
            json.dump(opts, f)
        os.replace(stamp + ".tmp", stamp)


def load_rendered(folder, count, rng, crops=2):
    """128x128 crops of rendered scenes: one on a trunk (if any), one on a post or at random."""
    xs, ys = [], []
    for i in range(count):
        stem = os.path.join(folder, f"scene-{i:05d}")
        im = Image.open(stem + ".jpg").convert("RGB")
        size = None
        if im.height < SIZE:  # a wide camera: zoom in until a crop fits
            size = (round(im.width * SIZE / im.height), SIZE)
            im = im.resize(size, Image.BILINEAR)
        x = np.asarray(im, dtype=np.float32) / 255.0
        t, p = read_masks(stem, size)
        h, w = t.shape
        starts = []
        for m in (t, p):
            cols = np.nonzero(m.any(axis=0))[0]
            if len(cols):
                c = int(cols[rng.integers(0, len(cols))])
                starts.append(int(np.clip(c - SIZE // 2, 0, w - SIZE)))
        while len(starts) < crops:
            starts.append(int(rng.integers(0, w - SIZE + 1)))
        for x0 in starts[:crops]:
            y0 = int(rng.integers(0, h - SIZE + 1))
            sl = (slice(y0, y0 + SIZE), slice(x0, x0 + SIZE))
            xs.append(x[sl].transpose(2, 0, 1))
            ys.append(np.stack([t[sl], p[sl]]))
    return torch.tensor(np.stack(xs)), torch.tensor(np.stack(ys))
