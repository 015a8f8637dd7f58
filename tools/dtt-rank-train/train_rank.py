#!/usr/bin/env python3
"""Train the dtt object-ranking CNN (after Mercier et al. 2017, "Deep Object
Ranking for Template Matching") from synthetic composites, export it to ONNX
for OpenCV's cv::dnn and write the ranker descriptor.

Subcommands:
  train      train (or fine-tune) the network, export PREFIX.onnx + PREFIX.json
  crops      build the small committed set of real LM-O crops (PNG + JSON)
  reference  run the PyTorch model on the committed crops, write the check file
  prototype  add a new object's prototype to an existing descriptor (no training)
  prototypes remake every prototype of a descriptor from composites, the way `prototype`
             makes a new object's, so that objects the network never saw can be added

Needs Python 3, torch, numpy, opencv (cv2) and onnx.
"""

import argparse
import glob
import io
import json
import math
import os
import random
import sys
import tempfile
import time

EXIT_USAGE = 2
EXIT_FAIL = 1

ATTRIBUTION = ("LM-O dataset, Brachmann et al. 2014 / Hinterstoisser et al. 2012, "
               "BOP release, CC BY 4.0")
LMO_NAMES = {1: "ape", 5: "can", 6: "cat", 8: "driller", 9: "duck",
             10: "eggbox", 11: "glue", 12: "holepuncher"}
MEAN = [0.485, 0.456, 0.406]   # RGB, ImageNet-like
STD = [0.229, 0.224, 0.225]
SIZE = 96
CONTEXT = 1.5
SCENE = "test/000002"


class Failure(Exception):
    """An error that ends the run with exit code 1 and a clear message."""


class UsageError(Exception):
    """Bad usage: exit code 2."""


def log(msg):
    print(msg, flush=True)


# ---------------------------------------------------------------------------
# Heavy imports (deferred so that --help is fast and a missing module is a
# clear message).
# ---------------------------------------------------------------------------
np = cv2 = torch = nn = F = None


def import_deps(need_torch=True):
    global np, cv2, torch, nn, F
    try:
        import numpy as _np
        import cv2 as _cv2
    except ImportError as e:
        raise Failure(f"cannot import {e.name}: install numpy and opencv-python "
                      f"(on Debian: python3-numpy python3-opencv) or run /usr/bin/python3")
    np, cv2 = _np, _cv2
    if need_torch:
        try:
            import torch as _torch
            import torch.nn as _nn
            import torch.nn.functional as _F
        except ImportError:
            raise Failure("cannot import torch (on Debian: python3-torch; the pyenv "
                          "python3 has none, run /usr/bin/python3)")
        torch, nn, F = _torch, _nn, _F


# ---------------------------------------------------------------------------
# Atomic writes
# ---------------------------------------------------------------------------
def atomic_write_bytes(path, data):
    d = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(d, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", dir=d)
    except OSError as e:
        raise Failure(f"{path}: cannot create a file in {d}: {e.strerror}")
    try:
        os.fchmod(fd, 0o644)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise Failure(f"{path}: write failed: {e.strerror}")


def atomic_write_json(path, obj, indent=None):
    atomic_write_bytes(path, (json.dumps(obj, indent=indent) + "\n").encode())


def atomic_write_png(path, img):
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise Failure(f"{path}: PNG encoding failed")
    atomic_write_bytes(path, buf.tobytes())


def read_json(path, what):
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise Failure(f"{path}: {what} not found")
    except json.JSONDecodeError as e:
        raise Failure(f"{path}: not valid JSON ({what}): {e}")
    except OSError as e:
        raise Failure(f"{path}: cannot read {what}: {e.strerror}")


def read_image(path, flags=None):
    img = cv2.imread(path, cv2.IMREAD_COLOR if flags is None else flags)
    if img is None:
        raise Failure(f"{path}: cannot read the image (missing or not an image)")
    return img


# ---------------------------------------------------------------------------
# The crop (bit-identical to the C++ side)
# ---------------------------------------------------------------------------
def crop_square(img, box, context=CONTEXT, size=None):
    """img: HxWx3 BGR uint8; box (x, y, w, h). Returns size x size (default: the network's
    input, SIZE) BGR uint8."""
    size = size or SIZE
    x, y, w, h = box
    cx = x + w / 2.0
    cy = y + h / 2.0
    side = max(1, int(math.floor(max(w, h) * context + 0.5)))
    x0 = int(math.floor(cx - side / 2.0 + 0.5))
    y0 = int(math.floor(cy - side / 2.0 + 0.5))
    x1, y1 = x0 + side, y0 + side
    H, W = img.shape[:2]
    ix0, iy0 = max(0, x0), max(0, y0)
    ix1, iy1 = min(W, x1), min(H, y1)
    if ix0 >= ix1 or iy0 >= iy1:
        # Entirely outside the image: the same as replicate padding, by index clamping.
        xs = np.clip(np.arange(x0, x1), 0, W - 1)
        ys = np.clip(np.arange(y0, y1), 0, H - 1)
        sub = img[ys][:, xs]
        return cv2.resize(sub, (size, size), interpolation=cv2.INTER_AREA)
    sub = img[iy0:iy1, ix0:ix1]
    top, left = iy0 - y0, ix0 - x0
    bottom, right = y1 - iy1, x1 - ix1
    if top or left or bottom or right:
        sub = cv2.copyMakeBorder(sub, top, bottom, left, right, cv2.BORDER_REPLICATE)
    return cv2.resize(sub, (size, size), interpolation=cv2.INTER_AREA)


def preprocess(crops_bgr, mean=MEAN, std=STD):
    """list/array of SxSx3 BGR uint8 -> float32 NCHW normalised RGB."""
    a = np.asarray(crops_bgr)
    if a.ndim == 3:
        a = a[None]
    a = a[..., ::-1].astype(np.float32) / 255.0
    a = (a - np.asarray(mean, np.float32)) / np.asarray(std, np.float32)
    return np.ascontiguousarray(a.transpose(0, 3, 1, 2))


# ---------------------------------------------------------------------------
# Network
# ---------------------------------------------------------------------------
def build_net(cfg):
    class Block(nn.Module):
        def __init__(self, cin, cout, stride):
            super().__init__()
            self.c1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
            self.b1 = nn.BatchNorm2d(cout)
            self.c2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
            self.b2 = nn.BatchNorm2d(cout)
            self.short = None
            if stride != 1 or cin != cout:
                self.short = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False),
                                           nn.BatchNorm2d(cout))

        def forward(self, x):
            y = F.relu(self.b1(self.c1(x)))
            y = self.b2(self.c2(y))
            s = x if self.short is None else self.short(x)
            return F.relu(y + s)

    class RankNet(nn.Module):
        def __init__(self, widths, blocks, dim, classes):
            super().__init__()
            w0 = widths[0]
            self.stem = nn.Sequential(nn.Conv2d(3, w0, 3, 2, 1, bias=False),
                                      nn.BatchNorm2d(w0), nn.ReLU(inplace=True),
                                      nn.MaxPool2d(3, 2, 1))
            layers = []
            cin = w0
            for i, (w, n) in enumerate(zip(widths, blocks)):
                for j in range(n):
                    layers.append(Block(cin, w, 2 if (j == 0 and i > 0) else 1))
                    cin = w
            self.stages = nn.Sequential(*layers)
            self.pool = nn.AdaptiveAvgPool2d(1)
            self.fc = nn.Linear(cin, dim)
            # cosine head: prototypes = normalised rows of W
            self.protos = nn.Parameter(torch.randn(classes, dim) * 0.1)

        def forward(self, x):          # -> un-normalised embedding (what ONNX exports)
            x = self.stages(self.stem(x))
            x = torch.flatten(self.pool(x), 1)
            return self.fc(x)

        def logits(self, emb, scale):
            return scale * F.linear(F.normalize(emb, dim=1), F.normalize(self.protos, dim=1))

    return RankNet(cfg["widths"], cfg["blocks"], cfg["dim"], cfg["classes"])


def count_macs(cfg):
    s = SIZE // 2
    macs = s * s * 27 * cfg["widths"][0]
    s //= 2
    cin = cfg["widths"][0]
    for i, (w, n) in enumerate(zip(cfg["widths"], cfg["blocks"])):
        for j in range(n):
            st = 2 if (j == 0 and i > 0) else 1
            s2 = (s + st - 1) // st
            macs += s2 * s2 * 9 * cin * w + s2 * s2 * 9 * w * w
            if st != 1 or cin != w:
                macs += s2 * s2 * cin * w
            s, cin = s2, w
    return macs + cin * cfg["dim"]


# ---------------------------------------------------------------------------
# Data: cut-outs, backgrounds, composites
# ---------------------------------------------------------------------------
def load_cutouts(root, names_expected=None):
    objs = os.path.join(root, "objects.txt")
    if not os.path.isfile(objs):
        raise Failure(f"{objs}: not found (is {root} a dtt-render-cutouts output folder?)")
    with open(objs) as f:
        names = [l.strip() for l in f if l.strip()]
    if not names:
        raise Failure(f"{objs}: lists no object")
    if names_expected is not None and names != names_expected:
        raise Failure(f"{objs}: objects {names} differ from the expected {names_expected}")
    views = {}
    for n in names:
        views[n] = read_cutout_folder(os.path.join(root, n), f" for object '{n}'")
    return names, views


def read_cutout_folder(folder, what=""):
    """Every BGRA cut-out PNG of one object's folder, sorted by name."""
    files = sorted(glob.glob(os.path.join(folder, "*.png")))
    if not files:
        raise Failure(f"{folder}: no cut-out PNG{what}")
    vs = []
    for p in files:
        im = cv2.imread(p, cv2.IMREAD_UNCHANGED)
        if im is None or im.ndim != 3 or im.shape[2] != 4:
            raise Failure(f"{p}: not a BGRA PNG cut-out")
        vs.append(im)
    return vs


def split_views(views, hold_every=10):
    """Every hold_every-th view (by file order) is held out for validation."""
    tr, va = {}, {}
    for n, vs in views.items():
        va[n] = [v for i, v in enumerate(vs) if i % hold_every == 0]
        tr[n] = [v for i, v in enumerate(vs) if i % hold_every != 0] or vs
    return tr, va


def load_backgrounds(root):
    files = sorted(glob.glob(os.path.join(root, "*.jpg")) + glob.glob(os.path.join(root, "*.png")))
    files.sort(key=os.path.basename)
    if not files:
        raise Failure(f"{root}: no background *.jpg/*.png found (install opencv-doc or pass --backgrounds)")
    train, val = [], []
    kept = 0
    for p in files:
        im = cv2.imread(p, cv2.IMREAD_COLOR)
        if im is None or min(im.shape[:2]) < 100:
            continue
        if os.path.basename(p).startswith("right"):
            continue   # right*.jpg: the other halves of the left*.jpg stereo chessboard pairs
        # skip near-uniform / synthetic images (few distinct grey levels)
        g = cv2.cvtColor(cv2.resize(im, (64, 64), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2GRAY)
        if len(np.unique(g)) < 24 or float(g.std()) < 12:
            continue
        (val if kept % 5 == 4 else train).append(im)
        kept += 1
    if not train or not val:
        raise Failure(f"{root}: too few usable background photos ({kept})")
    return train, val


def _resize(img, w, h):
    interp = cv2.INTER_AREA if w * h < img.shape[0] * img.shape[1] else cv2.INTER_LINEAR
    return cv2.resize(img, (max(1, w), max(1, h)), interpolation=interp)


def bg_canvas(rng, bgs, W, H):
    bg = bgs[rng.integers(len(bgs))]
    bh, bw = bg.shape[:2]
    # random window at a random scale
    f = rng.uniform(0.3, 1.0)
    ww = max(8, int(bw * f))
    wh = max(8, int(ww * H / W))
    if wh > bh:
        wh = bh
        ww = max(8, int(wh * W / H))
    ww = min(ww, bw)
    x = rng.integers(0, bw - ww + 1)
    y = rng.integers(0, bh - wh + 1)
    c = _resize(bg[y:y + wh, x:x + ww], W, H)
    if rng.random() < 0.5:
        c = c[:, ::-1]
    return np.ascontiguousarray(c)


def color_jitter_obj(rng, bgr):
    """Render -> Kinect-like: duller, darker or brighter, slight hue shift."""
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV).astype(np.float32)
    hsv[..., 0] = (hsv[..., 0] + rng.uniform(-5, 5)) % 180
    hsv[..., 1] *= rng.uniform(0.35, 1.1)
    hsv[..., 2] *= rng.uniform(0.6, 1.3)
    hsv = np.clip(hsv, 0, [179, 255, 255]).astype(np.uint8)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)


def photometric(rng, img, strength=1.0):
    """Global brightness/contrast/saturation/gamma/tint, blur, noise (uint8 BGR)."""
    a = img.astype(np.float32) / 255.0
    if rng.random() < 0.8 * strength:
        g = a.mean(axis=2, keepdims=True)
        a = g + (a - g) * rng.uniform(0.5, 1.2)          # saturation
    if rng.random() < 0.8 * strength:
        m = a.mean()
        a = (a - m) * rng.uniform(0.6, 1.3) + m + rng.uniform(-0.15, 0.15)
    if rng.random() < 0.5 * strength:
        a = a * rng.uniform(0.9, 1.1, size=3).astype(np.float32)   # white balance
    a = np.clip(a, 0, 1)
    if rng.random() < 0.5 * strength:
        a = a ** rng.uniform(0.7, 1.5)
    out = a * 255.0
    r = rng.random()
    if r < 0.6 * strength:
        s = rng.uniform(0.3, 1.4)
        out = cv2.GaussianBlur(out, (0, 0), s)
    elif r < 0.7 * strength:
        k = int(rng.integers(3, 6))
        ker = np.zeros((k, k), np.float32)
        if rng.random() < 0.5:
            ker[k // 2, :] = 1.0 / k
        else:
            ker[:, k // 2] = 1.0 / k
        out = cv2.filter2D(out, -1, ker)
    if rng.random() < 0.7 * strength:
        out = out + rng.normal(0, rng.uniform(1, 8), out.shape).astype(np.float32)
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def paste(canvas, obj_bgra, x, y):
    """Alpha-paste obj at (x, y) (may be partly outside). Returns the full-canvas mask."""
    H, W = canvas.shape[:2]
    h, w = obj_bgra.shape[:2]
    mask = np.zeros((H, W), bool)
    x0, y0 = max(0, x), max(0, y)
    x1, y1 = min(W, x + w), min(H, y + h)
    if x0 >= x1 or y0 >= y1:
        return mask
    o = obj_bgra[y0 - y:y1 - y, x0 - x:x1 - x]
    al = o[..., 3:4].astype(np.float32) / 255.0
    reg = canvas[y0:y1, x0:x1].astype(np.float32)
    canvas[y0:y1, x0:x1] = (o[..., :3] * al + reg * (1 - al) + 0.5).astype(np.uint8)
    mask[y0:y1, x0:x1] = o[..., 3] > 127
    return mask


def prep_view(rng, view, L):
    """Scale a BGRA cut-out so that its longer side is L, jitter aspect and colour."""
    h, w = view.shape[:2]
    f = L / max(h, w)
    asp = rng.uniform(0.9, 1.1)
    nw, nh = max(2, int(round(w * f * asp))), max(2, int(round(h * f / asp)))
    v = _resize(view, nw, nh)
    out = v.copy()
    out[..., :3] = color_jitter_obj(rng, v[..., :3])
    return out


def random_blob(rng, bgs, w, h):
    """A background-texture occluder of a random shape (BGRA)."""
    tex = bg_canvas(rng, bgs, w, h)
    m = np.zeros((h, w), np.uint8)
    if rng.random() < 0.5:
        cv2.ellipse(m, (w // 2, h // 2), (max(1, w // 2), max(1, h // 2)),
                    float(rng.uniform(0, 180)), 0, 360, 255, -1)
    else:
        n = int(rng.integers(3, 7))
        pts = np.stack([rng.uniform(0, w, n), rng.uniform(0, h, n)], 1).astype(np.int32)
        cv2.fillConvexPoly(m, cv2.convexHull(pts), 255)
    if rng.random() < 0.5:
        tex = (tex.astype(np.float32) * rng.uniform(0.3, 1.2)).clip(0, 255).astype(np.uint8)
    return np.dstack([tex, m])


def jitter_box(rng, box):
    x, y, w, h = box
    s = rng.uniform(0.85, 1.2)
    nw = w * s * rng.uniform(0.95, 1.05)
    nh = h * s * rng.uniform(0.95, 1.05)
    cx = x + w / 2 + rng.uniform(-0.1, 0.1) * w
    cy = y + h / 2 + rng.uniform(-0.1, 0.1) * h
    return (cx - nw / 2, cy - nh / 2, nw, nh)


def make_composite(rng, k, names, views, bgs, hard=True):
    """One training/validation sample for object index k: returns the 96x96 BGR crop."""
    for _attempt in range(10):
        L = int(round(math.exp(rng.uniform(math.log(30), math.log(200)))))
        main = prep_view(rng, views[names[k]][rng.integers(len(views[names[k]]))], L)
        oh, ow = main.shape[:2]
        CW = int(max(ow, oh) * 2.2) + 16
        CH = CW
        canvas = bg_canvas(rng, bgs, CW, CH)
        ox = (CW - ow) // 2 + int(rng.integers(-CW // 10, CW // 10 + 1))
        oy = (CH - oh) // 2 + int(rng.integers(-CH // 10, CH // 10 + 1))
        # distractors behind / around (other objects of the set)
        others = [i for i in range(len(names)) if i != k]
        nd = int(rng.integers(1, 6)) if hard else int(rng.integers(0, 2))
        for _ in range(nd):
            if others and rng.random() < 0.75:
                j = others[rng.integers(len(others))]
                d = prep_view(rng, views[names[j]][rng.integers(len(views[names[j]]))],
                              int(L * rng.uniform(0.5, 1.5)))
            else:
                bw_, bh_ = int(L * rng.uniform(0.3, 1.0)) + 4, int(L * rng.uniform(0.3, 1.0)) + 4
                d = random_blob(rng, bgs, bw_, bh_)
            ang = rng.uniform(0, 2 * math.pi)
            r = rng.uniform(0.3, 0.8) * (max(ow, oh) + max(d.shape[:2]))
            dx = int(ox + ow / 2 + math.cos(ang) * r - d.shape[1] / 2)
            dy = int(oy + oh / 2 + math.sin(ang) * r - d.shape[0] / 2)
            paste(canvas, d, dx, dy)
        mask = paste(canvas, main, ox, oy)
        full = int(mask.sum())
        if full < 20:
            continue
        # occluders in front
        if rng.random() < (0.65 if hard else 0.3):
            for _ in range(int(rng.integers(1, 3))):
                if others and rng.random() < 0.5:
                    j = others[rng.integers(len(others))]
                    d = prep_view(rng, views[names[j]][rng.integers(len(views[names[j]]))],
                                  int(L * rng.uniform(0.4, 1.1)))
                else:
                    d = random_blob(rng, bgs, int(L * rng.uniform(0.2, 0.8)) + 4,
                                    int(L * rng.uniform(0.2, 0.8)) + 4)
                # centre on the object's border region
                px = ox + int(rng.uniform(0, 1) * ow) + int(rng.choice([-1, 1]) * ow * rng.uniform(0.2, 0.5))
                py = oy + int(rng.uniform(0, 1) * oh) + int(rng.choice([-1, 1]) * oh * rng.uniform(0.2, 0.5))
                dx, dy = px - d.shape[1] // 2, py - d.shape[0] // 2
                trial = canvas.copy()
                occ = paste(trial, d, dx, dy)
                vis = mask & ~occ
                if vis.sum() >= 0.5 * full:
                    canvas, mask = trial, vis
        ys, xs = np.nonzero(mask)
        if len(xs) < 10:
            continue
        box = (int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1))
        crop = crop_square(canvas, jitter_box(rng, box))
        return photometric(rng, crop, 1.0 if hard else 0.7)
    raise Failure(f"cannot compose a sample of object '{names[k]}' (cut-outs too small?)")


def real_frame_crops(data, frame, names):
    """GT crops source of one real frame: (frame image, [(k, bbox_visib)])."""
    img, insts = load_frame(data, frame)
    out = []
    for oid, bb, vf in insts:
        name = LMO_NAMES.get(oid)
        if name in names and bb[2] > 0 and bb[3] > 0:
            out.append((names.index(name), bb))
    if not out:
        raise Failure(f"frame {frame}: no ground-truth instance of the objects {names}")
    return img, out


def make_real_sample(rng, img, inst):
    k, bb = inst[rng.integers(len(inst))]
    crop = crop_square(img, jitter_box(rng, bb))
    return k, photometric(rng, crop, 0.8)


_W = {}


def make_batch(step):
    """Batch `step`: its own RNG stream (seed, step), so the result does not depend on
    which process makes it or when."""
    w = _W
    rng = np.random.default_rng([w["seed"], step])
    ks, xs = [], []
    for _ in range(w["batch"]):
        if w["real_inst"] is not None and rng.random() < 1.0 / w["real_every"]:
            k, c = make_real_sample(rng, w["real_img"], w["real_inst"])
        else:
            k = int(rng.integers(len(w["names"])))
            c = make_composite(rng, k, w["names"], w["views"], w["bgs"])
        ks.append(k)
        xs.append(c)
    return preprocess(xs), np.asarray(ks, np.int64)


# ---------------------------------------------------------------------------
# LM-O real data
# ---------------------------------------------------------------------------
_gt_cache = {}


def lmo_gt(data):
    if data not in _gt_cache:
        sd = os.path.join(data, "lmo", SCENE)
        gt = read_json(os.path.join(sd, "scene_gt.json"), "LM-O ground truth")
        info = read_json(os.path.join(sd, "scene_gt_info.json"), "LM-O ground-truth info")
        _gt_cache[data] = (gt, info)
    return _gt_cache[data]


def lmo_frames(data):
    rgb = os.path.join(data, "lmo", SCENE, "rgb")
    files = sorted(glob.glob(os.path.join(rgb, "*.png")))
    if not files:
        raise Failure(f"{rgb}: no LM-O frame found (set --data or DTT_DATA)")
    return [int(os.path.splitext(os.path.basename(f))[0]) for f in files]


def load_frame(data, frame):
    gt, info = lmo_gt(data)
    key = str(int(frame))
    p = os.path.join(data, "lmo", SCENE, "rgb", "%06d.png" % int(frame))
    if key not in gt or key not in info:
        raise Failure(f"{os.path.join(data, 'lmo', SCENE)}: no ground truth for frame {frame}")
    img = read_image(p)
    insts = [(int(a["obj_id"]), [int(v) for v in b["bbox_visib"]], float(b["visib_fract"]))
             for a, b in zip(gt[key], info[key])]
    return img, insts


def real_eval_set(data, names, exclude):
    """All GT instances of all frames except `exclude`: (crops, labels, visib)."""
    crops, labels, vis = [], [], []
    skipped = 0
    for fr in lmo_frames(data):
        if fr in exclude:
            continue
        img, insts = load_frame(data, fr)
        for oid, bb, vf in insts:
            name = LMO_NAMES.get(oid)
            if name not in names:
                continue
            if bb[2] <= 0 or bb[3] <= 0:
                skipped += 1
                continue
            crops.append(crop_square(img, bb))
            labels.append(names.index(name))
            vis.append(vf)
    return np.asarray(crops), np.asarray(labels), np.asarray(vis), skipped


# ---------------------------------------------------------------------------
# Metrics
# ---------------------------------------------------------------------------
def ranks_of(scores, labels):
    s = np.asarray(scores)
    true = s[np.arange(len(labels)), labels]
    return 1 + (s > true[:, None]).sum(1)


def figures(scores, labels):
    if len(labels) == 0:
        return {"count": 0}
    r = ranks_of(scores, labels)
    return {"count": int(len(labels)), "accuracy": round(float((r == 1).mean()), 4),
            "average_rank": round(float(r.mean()), 4)}


def embed_torch(net, x, batch=128):
    net.eval()
    outs = []
    with torch.no_grad():
        for i in range(0, len(x), batch):
            outs.append(net(torch.from_numpy(preprocess(x[i:i + batch]))).numpy())
    return np.concatenate(outs) if outs else np.zeros((0, 1), np.float32)


def scores_from_emb(emb, protos, scale):
    e = emb / np.maximum(np.linalg.norm(emb, axis=1, keepdims=True), 1e-12)
    logits = scale * e @ protos.T
    logits -= logits.max(1, keepdims=True)
    p = np.exp(logits)
    return p / p.sum(1, keepdims=True)


def net_protos(net):
    with torch.no_grad():
        return F.normalize(net.protos, dim=1).numpy().astype(np.float64)


# ---------------------------------------------------------------------------
# ONNX export and cv2.dnn parity
# ---------------------------------------------------------------------------
def export_onnx(net, path):
    import onnx
    net.eval()
    buf = io.BytesIO()
    dummy = torch.zeros(1, 3, SIZE, SIZE)
    torch.onnx.export(net, dummy, buf, opset_version=11, input_names=["input"],
                      output_names=["embedding"], dynamic_axes={"input": {0: "N"}, "embedding": {0: "N"}},
                      do_constant_folding=True)
    data = buf.getvalue()
    model = onnx.load_from_string(data)
    onnx.checker.check_model(model)
    allowed = {"Conv", "BatchNormalization", "Relu", "MaxPool", "Add", "GlobalAveragePool",
               "Flatten", "Reshape", "Gemm"}
    used = {n.op_type for n in model.graph.node}
    bad = used - allowed
    if bad:
        raise Failure(f"{path}: the exported graph uses ops cv::dnn 4.6 may not read: {sorted(bad)}")
    atomic_write_bytes(path, data)
    return sorted(used)


def dnn_embed(onnx_path, crops):
    net = cv2.dnn.readNetFromONNX(onnx_path)
    net.setPreferableBackend(cv2.dnn.DNN_BACKEND_OPENCV)
    net.setPreferableTarget(cv2.dnn.DNN_TARGET_CPU)
    net.setInput(preprocess(crops), "input")
    return net.forward("embedding")


def check_parity(net, onnx_path, crops, tol=1e-4):
    try:
        ref = embed_torch(net, crops)
        got = dnn_embed(onnx_path, crops)
    except cv2.error as e:
        raise Failure(f"{onnx_path}: cv2.dnn cannot load or run the network: {e}")
    if got.shape != ref.shape:
        raise Failure(f"{onnx_path}: cv2.dnn output shape {got.shape} != PyTorch {ref.shape}")
    d = float(np.abs(got - ref).max())
    if not d <= tol:
        raise Failure(f"{onnx_path}: cv2.dnn embeddings differ from PyTorch by {d:.3g} > {tol}")
    return d


# ---------------------------------------------------------------------------
# train
# ---------------------------------------------------------------------------
def seed_all(seed, threads):
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    torch.set_num_threads(threads)


def cmd_train(a):
    import_deps()
    seed_all(a.seed, a.threads)
    t_start = time.time()
    if a.tiny:
        a.steps, a.batch, a.val = min(a.steps, 5), min(a.batch, 8), min(a.val, 32)
    names, views = load_cutouts(a.cutouts)
    tr_views, va_views = split_views(views)
    tr_bg, va_bg = load_backgrounds(a.backgrounds)
    log(f"cut-outs: {len(names)} objects ({', '.join(names)}), "
        f"{sum(len(v) for v in tr_views.values())} training / {sum(len(v) for v in va_views.values())} "
        f"validation views; backgrounds: {len(tr_bg)} training / {len(va_bg)} validation")

    global SIZE
    cfg = {"widths": a.widths, "blocks": a.blocks, "dim": a.dim, "classes": len(names), "size": a.size}
    init = None
    if a.init:
        try:
            init = torch.load(a.init, map_location="cpu")
        except FileNotFoundError:
            raise Failure(f"{a.init}: --init model not found")
        except Exception as e:
            raise Failure(f"{a.init}: cannot load the PyTorch model: {e}")
        if init.get("names") != names:
            raise Failure(f"{a.init}: trained for objects {init.get('names')}, not {names}")
        cfg = init["config"]
    SIZE = int(cfg.get("size", 96))  # the input side is part of the network (checkpoints before it: 96)
    net = build_net(cfg)
    if init:
        net.load_state_dict(init["state"])
    log(f"network: input {SIZE}, widths {cfg['widths']} blocks {cfg['blocks']} embedding {cfg['dim']}, "
        f"{sum(p.numel() for p in net.parameters())} parameters, "
        f"{count_macs(cfg) / 1e6:.1f} M multiply-adds per crop")

    real_img = real_inst = None
    if a.real_frame is not None:
        if a.real_frame < 0:
            raise UsageError("--real-frame must be a frame number >= 0")
        real_img, real_inst = real_frame_crops(a.data, a.real_frame, names)
        log(f"real frame {a.real_frame}: {len(real_inst)} GT crops mixed in at 1 sample in {a.real_every}")

    # validation composites: held-out backgrounds and views, fixed seed
    vrng = np.random.default_rng(a.seed + 1000003)
    vlab = np.arange(a.val) % len(names)
    vx = np.asarray([make_composite(vrng, int(k), names, va_views, va_bg) for k in vlab])

    real = None
    if not a.no_real_eval:
        if os.path.isdir(os.path.join(a.data, "lmo", SCENE, "rgb")):
            excl = {3} | ({a.real_frame} if a.real_frame is not None else set())
            real = real_eval_set(a.data, names, excl)
            log(f"real LM-O evaluation: {len(real[1])} crops (frames except {sorted(excl)}), "
                f"{int((real[2] >= 0.1).sum())} with visib_fract >= 0.1")
        else:
            log(f"note: no LM-O data under {os.path.join(a.data, 'lmo', SCENE)}; real evaluation skipped")

    scale = a.scale
    opt = torch.optim.AdamW(net.parameters(), lr=a.lr, weight_decay=a.wd)
    warm = max(1, min(a.warmup, a.steps // 10)) if not a.init else 1

    def lr_at(s):
        if s < warm:
            return a.lr * (s + 1) / warm
        p = (s - warm) / max(1, a.steps - warm)
        return a.lr * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * p)))

    def evaluate():
        protos = net_protos(net)
        out = {}
        out["composites"] = figures(scores_from_emb(embed_torch(net, vx), protos, scale), vlab)
        if real is not None and len(real[1]):
            rs = scores_from_emb(embed_torch(net, real[0]), protos, scale)
            m = real[2] >= 0.1
            out["real_visib_0.1"] = figures(rs[m], real[1][m])
            out["real_all"] = figures(rs, real[1])
        return out

    t0 = time.time()
    seen = 0
    run_loss = run_acc = 0.0
    run_n = 0
    gen_t = 0.0
    global _W
    _W = {"names": names, "views": tr_views, "bgs": tr_bg, "real_img": real_img,
          "real_inst": real_inst, "real_every": a.real_every, "batch": a.batch, "seed": a.seed}
    pool = None
    pending = {}
    if a.workers > 0:
        import multiprocessing as mp
        pool = mp.get_context("fork").Pool(a.workers)

    def get_batch(step):
        if pool is None:
            return make_batch(step)
        for s2 in range(step, min(a.steps, step + 4 * a.workers)):
            if s2 not in pending:
                pending[s2] = pool.apply_async(make_batch, (s2,))
        return pending.pop(step).get()

    for step in range(a.steps):
        net.train()
        tg = time.time()
        xs, ks = get_batch(step)
        x = torch.from_numpy(xs)
        y = torch.from_numpy(ks)
        gen_t += time.time() - tg
        for g in opt.param_groups:
            g["lr"] = lr_at(step)
        logits = net.logits(net(x), scale)
        loss = F.cross_entropy(logits, y, label_smoothing=a.smoothing)
        opt.zero_grad()
        loss.backward()
        opt.step()
        seen += a.batch
        run_loss += float(loss) * a.batch
        run_acc += float((logits.argmax(1) == y).float().sum())
        run_n += a.batch
        if (step + 1) % a.log_every == 0 or step + 1 == a.steps:
            el = time.time() - t0
            log(f"step {step + 1}/{a.steps} loss {run_loss / run_n:.4f} train-acc {run_acc / run_n:.3f} "
                f"lr {lr_at(step):.2e} {seen / el:.1f} samples/s (data {100 * gen_t / el:.0f}%) "
                f"elapsed {el:.0f}s")
            run_loss = run_acc = 0.0
            run_n = 0
        if a.eval_every and (step + 1) % a.eval_every == 0 and step + 1 < a.steps:
            log(f"eval at step {step + 1}: {json.dumps(evaluate())}")
    train_s = time.time() - t0
    if pool is not None:
        pool.close()
        pool.join()

    final = evaluate()
    final["train_seconds"] = round(train_s, 1)
    log(f"final: {json.dumps(final)}")

    # outputs
    prefix = a.out
    onnx_path = prefix + ".onnx"
    json_path = prefix + ".json"
    pt_path = a.save_pt or (prefix + ".pt")
    ops = export_onnx(net, onnx_path)
    diff = check_parity(net, onnx_path, vx[:16])
    log(f"{onnx_path}: ops {ops}; cv2.dnn vs PyTorch max abs diff {diff:.2e} (tolerance 1e-4)")
    buf = io.BytesIO()
    torch.save({"config": cfg, "names": names, "state": net.state_dict(), "scale": scale,
                "mean": MEAN, "std": STD}, buf)
    atomic_write_bytes(pt_path, buf.getvalue())
    protos = net_protos(net)
    desc = {
        "format": "dtt-ranker", "version": 1,
        "network": os.path.basename(onnx_path),
        "input": {"size": SIZE, "channels": "rgb", "mean": MEAN, "std": STD, "context": CONTEXT},
        "embedding": cfg["dim"], "scale": scale,
        "objects": [{"name": n, "prototype": [float(v) for v in protos[i]]} for i, n in enumerate(names)],
        "training": {
            "command": " ".join(["train_rank.py"] + sys.argv[1:]),
            "seed": a.seed, "steps": a.steps, "batch": a.batch, "threads": a.threads,
            "init": os.path.basename(a.init) if a.init else None,
            "real_frame": a.real_frame,
            "final": final,
        },
    }
    atomic_write_json(json_path, desc, indent=1)
    log(f"wrote {onnx_path}, {json_path}, {pt_path} (total {time.time() - t_start:.0f}s)")
    return 0


# ---------------------------------------------------------------------------
# crops
# ---------------------------------------------------------------------------
def cmd_crops(a):
    import_deps(need_torch=False)
    frames = [f for f in lmo_frames(a.data) if f != 3]
    cand = {n: [] for n in LMO_NAMES.values()}
    imgs = {}
    for fr in frames:
        _, insts = None, None
        gt, info = lmo_gt(a.data)
        for g, b in zip(gt[str(fr)], info[str(fr)]):
            n = LMO_NAMES.get(int(g["obj_id"]))
            bb = [int(v) for v in b["bbox_visib"]]
            if n and float(b["visib_fract"]) >= a.min_visib and bb[2] > 0 and bb[3] > 0:
                cand[n].append((fr, bb))
    tiles, entries = [], []
    names = [LMO_NAMES[k] for k in sorted(LMO_NAMES)]
    for n in names:
        c = cand[n]
        if len(c) < a.per_object:
            raise Failure(f"{a.data}: only {len(c)} instances of '{n}' with visib_fract >= {a.min_visib}")
        idx = [int(round(i * (len(c) - 1) / max(1, a.per_object - 1))) for i in range(a.per_object)]
        for i in idx:
            fr, bb = c[i]
            if fr not in imgs:
                imgs[fr] = load_frame(a.data, fr)[0]
            tiles.append(crop_square(imgs[fr], bb))
            entries.append({"object": n, "image_id": fr, "box": bb})
    cols = 8
    rows = (len(tiles) + cols - 1) // cols
    sheet = np.zeros((rows * SIZE, cols * SIZE, 3), np.uint8)
    for i, t in enumerate(tiles):
        r, c = divmod(i, cols)
        sheet[r * SIZE:(r + 1) * SIZE, c * SIZE:(c + 1) * SIZE] = t
    png = a.out + ".png"
    atomic_write_png(png, sheet)
    head = {"source": ATTRIBUTION, "tile": SIZE, "columns": cols, "context": CONTEXT,
            "note": "real LM-O test/000002 frames (never frame 3); box = bbox_visib; "
                    "tile i at row i // columns, column i % columns"}
    text = json.dumps(head, indent=1)[:-2] + ',\n "crops": [\n' + ",\n".join(
        "  " + json.dumps(e) for e in entries) + "\n ]\n}\n"
    json.loads(text)
    atomic_write_bytes(a.out + ".json", text.encode())
    log(f"wrote {png} ({len(tiles)} tiles) and {a.out}.json")
    return 0


def load_tiles(crops_prefix):
    meta = read_json(crops_prefix + ".json", "crop list")
    sheet = read_image(crops_prefix + ".png")
    t = int(meta.get("tile", SIZE))
    cols = int(meta.get("columns", 8))
    tiles = []
    for i, _ in enumerate(meta["crops"]):
        r, c = divmod(i, cols)
        tile = sheet[r * t:(r + 1) * t, c * t:(c + 1) * t]
        if tile.shape[:2] != (t, t):
            raise Failure(f"{crops_prefix}.png: too small for {len(meta['crops'])} tiles of {t} px")
        tiles.append(tile)
    return meta, np.asarray(tiles)


# ---------------------------------------------------------------------------
# reference
# ---------------------------------------------------------------------------
def cmd_reference(a):
    import_deps()
    torch.set_num_threads(a.threads)
    desc = read_json(a.model + ".json", "ranker descriptor")
    pt = a.pt or (a.model + ".pt")
    try:
        ck = torch.load(pt, map_location="cpu")
    except FileNotFoundError:
        raise Failure(f"{pt}: PyTorch model not found (pass --pt)")
    global SIZE
    SIZE = int(ck["config"].get("size", 96))
    net = build_net(ck["config"])
    net.load_state_dict(ck["state"])
    net.eval()
    names = [o["name"] for o in desc["objects"]]
    meta, tiles = load_tiles(a.crops)
    if tiles.shape[1] != SIZE:  # as rankingCrop(tile, whole tile, context 1, SIZE) would cut them
        tiles = np.asarray([crop_square(t, (0, 0, t.shape[1], t.shape[0]), 1.0, SIZE) for t in tiles])
    emb = embed_torch(net, tiles)
    protos = np.asarray([o["prototype"] for o in desc["objects"]], np.float64)
    sc = scores_from_emb(emb.astype(np.float64), protos, float(desc["scale"]))
    try:
        labels = np.asarray([names.index(c["object"]) for c in meta["crops"]])
    except ValueError as e:
        raise Failure(f"{a.crops}.json: object not in {a.model}.json: {e}")
    r = ranks_of(sc, labels)
    onnx_path = os.path.join(os.path.dirname(a.model + ".json"), desc["network"])
    d = float(np.abs(dnn_embed(onnx_path, tiles) - emb).max())
    if d > 1e-4:
        raise Failure(f"{onnx_path}: cv2.dnn embeddings differ from PyTorch by {d:.3g} on the tiles")
    out = {"network": os.path.basename(a.model + ".json"), "crops": os.path.basename(a.crops + ".png"),
           "tolerance": 1e-4,
           "embeddings": [[float(v) for v in e] for e in emb],
           "scores": [[float(v) for v in s] for s in sc],
           "top1": [names[int(i)] for i in sc.argmax(1)],
           "top1_index": [int(i) for i in sc.argmax(1)],
           "truth": [c["object"] for c in meta["crops"]],
           "ranks": [int(v) for v in r],
           "accuracy": float((r == 1).mean()), "average_rank": float(r.mean())}
    atomic_write_json(a.out, out)
    log(f"wrote {a.out}: top-1 {out['accuracy']:.3f}, average rank {out['average_rank']:.3f}, "
        f"cv2.dnn vs PyTorch max abs diff {d:.2e}")
    return 0


# ---------------------------------------------------------------------------
# prototype
# ---------------------------------------------------------------------------
def open_descriptor(path):
    """Reads a descriptor; composites are cut at its network's input side from then on."""
    global SIZE
    desc = read_json(path, "ranker descriptor")
    if desc.get("format") != "dtt-ranker":
        raise Failure(f"{path}: not a dtt-ranker descriptor (format {desc.get('format')!r})")
    try:
        SIZE = int(desc["input"]["size"])
    except (KeyError, TypeError, ValueError):
        raise Failure(f"{path}: no integer input.size")
    onnx_path = os.path.join(os.path.dirname(os.path.abspath(path)), desc["network"])
    if not os.path.isfile(onnx_path):
        raise Failure(f"{onnx_path}: network named by {path} not found")
    return desc, onnx_path


def composite_embeddings(onnx_path, name, views, bgs, samples, seed):
    """Un-normalised embeddings of `samples` plain composites of one object (seeded)."""
    rng = np.random.default_rng(seed)
    crops = np.asarray([make_composite(rng, 0, [name], {name: views}, bgs, hard=False) for _ in range(samples)])
    return dnn_embed(onnx_path, crops).astype(np.float64)


def mean_direction(emb):
    """The normalised mean of the normalised embeddings."""
    e = emb / np.maximum(np.linalg.norm(emb, axis=1, keepdims=True), 1e-12)
    p = e.mean(0)
    return p / max(np.linalg.norm(p), 1e-12)


def cmd_prototype(a):
    import_deps(need_torch=False)
    desc, onnx_path = open_descriptor(a.descriptor)
    names = [o["name"] for o in desc["objects"]]
    if a.name in names and not a.replace:
        raise Failure(f"{a.descriptor}: already has an object '{a.name}' (pass --replace)")
    vs = read_cutout_folder(a.cutouts)
    bgs, _ = load_backgrounds(a.backgrounds)
    if "prototypes_from" not in desc and a.name not in names:
        log(f"note: the prototypes of {a.descriptor} are the network's trained weights; a new object's "
            f"prototype competes with them only after 'prototypes' remade them from composites "
            f"(docs/RANKING.md)")
    p = mean_direction(composite_embeddings(onnx_path, a.name, vs, bgs, a.samples, a.seed))
    entry = {"name": a.name, "prototype": [float(v) for v in p], "added_from": os.path.basename(
        os.path.normpath(a.cutouts)), "samples": a.samples}
    if a.name in names:
        desc["objects"][names.index(a.name)] = entry
    else:
        desc["objects"].append(entry)
    atomic_write_json(a.descriptor, desc, indent=1)
    log(f"{a.descriptor}: prototype of '{a.name}' from {len(vs)} views, {a.samples} composites")
    return 0


# ---------------------------------------------------------------------------
# prototypes
# ---------------------------------------------------------------------------
def cmd_prototypes(a):
    """Every prototype becomes the normalised mean of its object's composite embeddings, the
    estimate `prototype` makes for a new object. The trained weights are sharper estimates than
    such means, so a new object's mean next to them loses or wins on the estimator, not on the
    crop: measured with glue held out of training, its mean next to the 7 trained weights ranked
    glue first on every crop; next to 7 means it ranks like the others (docs/RANKING.md)."""
    import_deps(need_torch=False)
    desc, onnx_path = open_descriptor(a.descriptor)
    bgs, _ = load_backgrounds(a.backgrounds)
    for o in desc["objects"]:
        folder = os.path.join(a.cutouts, o["name"])
        if not os.path.isdir(folder):
            raise Failure(f"{folder}: no cut-outs of '{o['name']}' (every object of the descriptor needs its folder)")
        o["prototype"] = [float(v) for v in mean_direction(
            composite_embeddings(onnx_path, o["name"], read_cutout_folder(folder), bgs, a.samples, a.seed))]
        o["samples"] = a.samples
        o.pop("added_from", None)  # `prototype`'s record; remade from --cutouts now
        log(f"{o['name']}: prototype from {a.samples} composites")
    desc["prototypes_from"] = {"cutouts": os.path.basename(os.path.normpath(a.cutouts)), "samples": a.samples,
                               "seed": a.seed}
    atomic_write_json(a.descriptor, desc, indent=1)
    log(f"{a.descriptor}: {len(desc['objects'])} prototypes remade from composites")
    return 0


# ---------------------------------------------------------------------------
def int_list(s):
    try:
        v = [int(x) for x in s.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {s!r}")
    if not v or min(v) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers, got {s!r}")
    return v


def positive(s):
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {s!r}")
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {s!r}")
    return v


def composite_args(parser, bg_default):
    """The options of the commands that make prototypes from composites."""
    parser.add_argument("--backgrounds", default=bg_default)
    parser.add_argument("--samples", type=positive, default=200, help="composites an object")
    parser.add_argument("--seed", type=int, default=1)


def main(argv=None):
    data_default = os.environ.get("DTT_DATA", "../shared/data")
    bg_default = "/usr/share/doc/opencv-doc/examples/data"
    p = argparse.ArgumentParser(
        prog="train_rank.py",
        description="Train the dtt object-ranking CNN (crop around a region -> which object, "
                    "scores for each), export ONNX for cv::dnn and the ranker descriptor.",
        epilog="Example: train_rank.py train --cutouts /tmp/cut600 --out /tmp/rankA --steps 3000\n"
               "Exit codes: 0 success, 1 failure, 2 bad usage.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", metavar="COMMAND")

    t = sub.add_parser("train", help="train / fine-tune, export PREFIX.onnx, PREFIX.json, PREFIX.pt",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter,
                       description="Train on synthetic composites (cut-outs pasted on real background "
                                   "photos, with occluders, distractors and photometric jitter), then "
                                   "export the embedding network to ONNX (opset 11, input 'input' "
                                   "[N,3,96,96], output 'embedding'), check it in cv2.dnn, and write "
                                   "the descriptor with the prototypes and the final figures.")
    t.add_argument("--cutouts", required=True, help="dtt-render-cutouts output folder (objects.txt, NAME/*.png)")
    t.add_argument("--out", required=True, help="output prefix: writes PREFIX.onnx, PREFIX.json, PREFIX.pt")
    t.add_argument("--save-pt", help="where to write the PyTorch checkpoint instead of PREFIX.pt")
    t.add_argument("--backgrounds", default=bg_default, help="folder of background photos (every 5th held out)")
    t.add_argument("--data", default=data_default, help="shared data root holding lmo/ (env DTT_DATA)")
    t.add_argument("--real-frame", type=int, help="LM-O frame whose GT crops are mixed into training (3)")
    t.add_argument("--real-every", type=positive, default=8, help="1 sample in N is a real-frame crop")
    t.add_argument("--init", help="fine-tune from this PREFIX.pt instead of training from scratch")
    t.add_argument("--steps", type=positive, default=3000)
    t.add_argument("--batch", type=positive, default=64)
    t.add_argument("--lr", type=float, default=3e-3)
    t.add_argument("--wd", type=float, default=5e-4, help="weight decay (AdamW)")
    t.add_argument("--warmup", type=int, default=100, help="warm-up steps")
    t.add_argument("--smoothing", type=float, default=0.1, help="label smoothing")
    t.add_argument("--scale", type=float, default=16.0, help="cosine-classifier scale (fixed)")
    t.add_argument("--widths", type=int_list, default=[32, 64, 128, 192], help="stage widths")
    t.add_argument("--blocks", type=int_list, default=[1, 1, 1, 1], help="basic blocks per stage")
    t.add_argument("--dim", type=positive, default=128, help="embedding size D")
    t.add_argument("--size", type=positive, default=96, help="input side in pixels (ignored with --init)")
    t.add_argument("--val", type=positive, default=800, help="validation composites")
    t.add_argument("--seed", type=int, default=1)
    t.add_argument("--threads", type=positive, default=2, help="torch threads")
    t.add_argument("--workers", type=int, default=1,
                   help="processes making the batches ahead (0: in the training process); "
                        "the batches do not depend on it")
    t.add_argument("--log-every", type=positive, default=50)
    t.add_argument("--eval-every", type=int, default=0, help="evaluate every N steps (0: only at the end)")
    t.add_argument("--no-real-eval", action="store_true", help="skip the evaluation on real LM-O crops")
    t.add_argument("--tiny", action="store_true", help="CI smoke mode: <= 5 steps, batch <= 8, 32 val composites")

    c = sub.add_parser("crops", help="build the committed real LM-O crop set (PNG tiles + JSON)",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    c.add_argument("--data", default=data_default, help="shared data root holding lmo/ (env DTT_DATA)")
    c.add_argument("--out", default="models/rank/lmo-crops", help="output prefix (.png, .json)")
    c.add_argument("--per-object", type=positive, default=4)
    c.add_argument("--min-visib", type=float, default=0.3)

    r = sub.add_parser("reference", help="run the PyTorch model on the committed tiles, write the check file",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    r.add_argument("--model", default="models/rank/lmo-rank", help="model prefix (PREFIX.json, PREFIX.onnx)")
    r.add_argument("--pt", help="PyTorch checkpoint (default PREFIX.pt)")
    r.add_argument("--crops", default="models/rank/lmo-crops", help="crop set prefix (.png, .json)")
    r.add_argument("--out", default="models/rank/lmo-rank.check.json")
    r.add_argument("--threads", type=positive, default=2)

    q = sub.add_parser("prototype", help="add a new object's prototype to a descriptor (no retraining)",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter,
                       description="Composites of the new object (its cut-out folder NAME/*.png) on "
                                   "background photos are embedded with the descriptor's ONNX in cv2.dnn; "
                                   "the prototype is the normalised mean of the normalised embeddings. "
                                   "The descriptor is rewritten atomically.")
    q.add_argument("--descriptor", required=True, help="ranker descriptor JSON to update")
    q.add_argument("--name", required=True, help="object name")
    q.add_argument("--cutouts", required=True, help="folder of the object's BGRA cut-outs (*.png)")
    composite_args(q, bg_default)
    q.add_argument("--replace", action="store_true", help="replace an existing object of that name")

    z = sub.add_parser("prototypes", help="remake every prototype of a descriptor from composites",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter,
                       description="Sets each object's prototype to the normalised mean of the normalised "
                                   "embeddings of its composites (its cut-out folder under --cutouts), as "
                                   "'prototype' does for a new object, in place of the network's trained "
                                   "weights. Run it before adding an object the network was not trained on. "
                                   "Rewrites the descriptor atomically.")
    z.add_argument("--descriptor", required=True, help="ranker descriptor JSON to update")
    z.add_argument("--cutouts", required=True, help="dtt-render-cutouts folder with a NAME/ folder per object")
    composite_args(z, bg_default)

    try:
        a = p.parse_args(argv)
    except SystemExit as e:
        return EXIT_USAGE if e.code not in (0, None) else 0
    if not a.cmd:
        p.print_usage(sys.stderr)
        print("train_rank.py: error: a COMMAND is required (train, crops, reference, prototype, prototypes)",
              file=sys.stderr)
        return EXIT_USAGE
    try:
        if a.cmd == "train" and len(a.widths) != len(a.blocks):
            raise UsageError("--widths and --blocks need the same number of stages")
        return {"train": cmd_train, "crops": cmd_crops, "reference": cmd_reference,
                "prototype": cmd_prototype, "prototypes": cmd_prototypes}[a.cmd](a)
    except UsageError as e:
        print(f"train_rank.py: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except Failure as e:
        print(f"train_rank.py: {e}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        print("train_rank.py: interrupted", file=sys.stderr)
        return EXIT_FAIL


if __name__ == "__main__":
    sys.exit(main())
