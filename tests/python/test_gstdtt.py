"""Tests of the gstdtt Python module (python/): training, model files, detection (against the
dtt-detect binary), evaluation, error handling, zero-copy arrays and the GIL.

Run by meson (`meson test python-gstdtt`), which puts the built module on PYTHONPATH and sets
DTT_DETECT to the built dtt-detect. The real data is read from $DTT_DATA (default
$DTT_DATA_DEFAULT, else ../shared/data beside the project); the tests that need it FAIL when it
is missing.
"""

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import numpy as np

import gstdtt

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))


def data_dir():
    return (os.environ.get("DTT_DATA") or os.environ.get("DTT_DATA_DEFAULT")
            or os.path.join(SOURCE_ROOT, "..", "shared", "data"))


def data_path(test, *parts):
    """A file of the real data; fails the test (never skips) when it is missing."""
    p = os.path.join(data_dir(), *parts)
    if not os.path.exists(p):
        test.fail(f"{p} is missing: the real data is not there (set DTT_DATA to the folder "
                  f"holding sbm/ and lmo/)")
    return p


# ---- a synthetic part -------------------------------------------------------------------------

def part_image(size=160):
    """An asymmetric part (an L with a hole and a tab) on black: the image (BGR) and its mask."""
    img = np.zeros((size, size, 3), np.uint8)
    mask = np.zeros((size, size), np.uint8)
    m = mask
    m[30:130, 30:70] = 255      # the L's upright
    m[95:130, 30:125] = 255     # its foot
    m[45:60, 70:95] = 255       # a tab
    m[105:120, 95:110] = 0      # a hole
    img[m > 0] = (60, 180, 230)
    return img, mask


PART_BOX = (30, 30, 95, 100)  # the mask's bounding box (x, y, w, h)


def scene(h, w, placements, background=40):
    """A frame with the part pasted at each (x, y) offset (of the part image's top-left corner)."""
    rng = np.random.default_rng(7)
    frame = np.full((h, w, 3), background, np.uint8)
    frame += rng.integers(0, 6, size=frame.shape, dtype=np.uint8)  # a little sensor noise
    img, mask = part_image()
    for x, y in placements:
        region = frame[y:y + img.shape[0], x:x + img.shape[1]]
        region[mask > 0] = img[mask > 0]
    return frame


def trained_part_model(**kw):
    model = gstdtt.Model()
    img, mask = part_image()
    stats = model.train_image(img, mask, name="part", **kw)
    return model, stats


class SyntheticPart(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.model, cls.stats = trained_part_model(rotations=(-180, 180, 15))

    def test_version(self):
        self.assertRegex(gstdtt.__version__, r"^\d+\.\d+\.\d+")

    def test_train_stats_and_properties(self):
        s = self.stats
        self.assertEqual(set(s), {"generated", "kept", "rejected_similar", "rejected_weak", "seconds"})
        self.assertEqual(s["generated"], 25)  # -180..180 in steps of 15
        self.assertGreater(s["kept"], 10)
        self.assertEqual(s["kept"] + s["rejected_similar"] + s["rejected_weak"], s["generated"])
        m = self.model
        self.assertEqual(m.objects, ["part"])
        self.assertEqual(m.num_objects, 1)
        self.assertEqual(m.num_templates, s["kept"])
        self.assertEqual(m.template_count("part"), s["kept"])
        with self.assertRaises(KeyError):
            m.template_count("nothing")
        self.assertEqual(m.params, {"pyramid": (4, 8), "weak_threshold": 10.0, "strong_threshold": 55.0,
                                    "vote": 5, "blur": 5})
        self.assertIsNone(m.camera)
        self.assertFalse(m.has_cascades)
        t = m.templates()
        self.assertEqual(len(t), s["kept"])
        self.assertTrue(all(x["object"] == "part" and x["features"] > 0 and x["has_shape"] for x in t))
        r = repr(m)
        self.assertIn("1 object (part)", r)
        self.assertIn(f"{s['kept']} templates", r)
        self.assertEqual(repr(gstdtt.Model()), "<gstdtt.Model: 0 objects, 0 templates, pyramid 4,8>")

    def test_detect_finds_the_part_where_it_was_placed(self):
        places = [(40, 60), (380, 250)]
        dets = self.model.detect(scene(480, 640, places))
        self.assertEqual(len(dets), 2, dets)
        found = sorted(tuple(d["box"][:2]) for d in dets)
        for (x, y), (bx, by) in zip(sorted(places), found):
            self.assertAlmostEqual(bx, x + PART_BOX[0], delta=3)
            self.assertAlmostEqual(by, y + PART_BOX[1], delta=3)
        for d in dets:
            self.assertEqual(d["object"], "part")
            self.assertGreaterEqual(d["score"], 80)
            self.assertAlmostEqual(d["rotation"], 0, delta=1e-6)
            self.assertAlmostEqual(d["box"][2], PART_BOX[2], delta=4)
            self.assertAlmostEqual(d["box"][3], PART_BOX[3], delta=4)
            self.assertIn("placement", d)
            self.assertIn("rbox", d)

    def test_detect_finds_a_rotated_part(self):
        frame = scene(480, 640, [(200, 150)])
        # np.rot90 turns the frame a quarter counter-clockwise on screen: the part turns with it.
        rotated = np.rot90(frame)
        dets = self.model.detect(rotated)
        self.assertEqual(len(dets), 1, dets)
        self.assertAlmostEqual(dets[0]["rotation"] % 360, 90, delta=1e-3)
        # Where the part's box went: (x, y) -> (y, W - 1 - x).
        x0, y0 = 200 + PART_BOX[0], 150 + PART_BOX[1]
        expect = (y0, 640 - (x0 + PART_BOX[2]))
        self.assertAlmostEqual(dets[0]["box"][0], expect[0], delta=4)
        self.assertAlmostEqual(dets[0]["box"][1], expect[1], delta=4)

    def test_detect_options(self):
        frame = scene(480, 640, [(40, 60), (380, 250)])
        self.assertEqual(len(self.model.detect(frame, max_detections=1)), 1)
        self.assertEqual(len(self.model.detect(frame, max_per_object=1)), 1)  # the scene holds one object, twice
        with self.assertRaises(ValueError):
            self.model.detect(frame, max_per_object=-1)
        self.assertEqual(self.model.detect(frame, objects=["part"]), self.model.detect(frame))
        self.assertEqual(self.model.detect(frame, threads=2), self.model.detect(frame))
        refined = self.model.detect(frame, refine="full", contour=True)
        self.assertEqual(len(refined), 2)
        self.assertTrue(all(d["refined"] and d["fit"] > 0.5 and len(d["contour"]) > 4 for d in refined))
        self.assertEqual(self.model.detect(np.full((480, 640, 3), 40, np.uint8)), [])
        grey = frame[:, :, 1].copy()
        self.assertEqual(len(self.model.detect(grey)), 2)
        with self.assertRaisesRegex(ValueError, "no object \"nothing\""):
            self.model.detect(frame, objects="nothing")
        for kw in ({"threshold": 101}, {"nms": -0.1}, {"threads": 0}, {"search": "best"},
                   {"nms_mode": "x"}, {"nms_overlap": "x"}, {"refine": "x"}, {"method": "x"},
                   {"search": "ranked"}, {"rank_confidence": 1.5}, {"rank_confidence": -1},
                   {"cascade_best": -1}, {"cascade_best": 65}):
            with self.assertRaises(ValueError, msg=str(kw)):
                self.model.detect(frame, **kw)

    def test_train_with_box_and_auto_mask(self):
        img, _ = part_image()
        m = gstdtt.Model()
        s = m.train_image(img, name="auto", auto_mask=True)
        self.assertGreater(s["kept"], 0)
        s2 = m.train_image(img, name="boxed", box=PART_BOX, scales=(0.9, 1.1, 0.1))
        self.assertEqual(s2["generated"], 3)
        self.assertEqual(m.objects, ["auto", "boxed"])
        # A bool mask works like a 0/255 one.
        _, mask = part_image()
        a, b = gstdtt.Model(), gstdtt.Model()
        a.train_image(img, mask, name="p")
        b.train_image(img, mask > 0, name="p")
        self.assertEqual(a.to_bytes(), b.to_bytes())

    def test_training_adds_to_an_object(self):
        m, s = trained_part_model()
        self.assertEqual(s["kept"], 1)
        img, mask = part_image()
        m.train_image(img, mask, name="part", rotations=90)
        self.assertEqual(m.objects, ["part"])
        self.assertEqual(m.template_count("part"), 2)

    def test_model_parameters(self):
        m = gstdtt.Model(pyramid=(5, 8, 8), blur=3)
        self.assertEqual(m.params["pyramid"], (5, 8, 8))
        self.assertEqual(m.params["blur"], 3)
        with self.assertRaises(ValueError):
            gstdtt.Model(pyramid=(4, 8, 8, 8, 8))
        with self.assertRaises(TypeError):
            gstdtt.Model((4, 8))  # keyword-only


class ModelFiles(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.model, _ = trained_part_model(rotations=(-30, 30, 15))
        cls.tmp = tempfile.TemporaryDirectory()

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def path(self, name):
        return os.path.join(self.tmp.name, name)

    def test_save_load_roundtrip(self):
        folder = self.path("roundtrip")
        os.mkdir(folder)
        p = os.path.join(folder, "part.dtt")
        self.model.save(p)
        loaded = gstdtt.Model.load(p)
        self.assertEqual(loaded.objects, self.model.objects)
        self.assertEqual(loaded.num_templates, self.model.num_templates)
        self.assertEqual(loaded.templates(), self.model.templates())
        self.assertEqual(loaded.to_bytes(), self.model.to_bytes())
        with open(p, "rb") as f:
            self.assertEqual(f.read(), self.model.to_bytes())
        frame = scene(300, 400, [(100, 80)])
        self.assertEqual(loaded.detect(frame), self.model.detect(frame))
        self.assertEqual(gstdtt.Model.from_bytes(self.model.to_bytes()).to_bytes(), self.model.to_bytes())
        # os.PathLike paths work too.
        import pathlib
        self.assertEqual(gstdtt.Model.load(pathlib.Path(p)).num_templates, self.model.num_templates)
        # No temporary file is left beside the model.
        self.assertEqual(os.listdir(folder), ["part.dtt"])
        os.remove(p)

    def test_missing_file(self):
        p = self.path("no-such-model.dtt")
        with self.assertRaises(FileNotFoundError) as cm:
            gstdtt.Model.load(p)
        self.assertEqual(cm.exception.filename, p)
        with self.assertRaises(gstdtt.ModelError) as cm:
            self.model.save(os.path.join(self.tmp.name, "no-such-folder", "m.dtt"))
        self.assertIn("no-such-folder", str(cm.exception))

    def test_corrupt_and_truncated_files(self):
        good = self.model.to_bytes()
        corrupt = bytearray(good)
        corrupt[len(good) // 2] ^= 0xFF
        cases = {
            "truncated.dtt": (good[: len(good) // 2], "truncated"),
            "header.dtt": (good[:10], "truncated"),
            "corrupt.dtt": (bytes(corrupt), "corrupt"),
            "garbage.dtt": (b"this is not a model at all, only text" * 10, "not a gst-dtt model"),
            "empty.dtt": (b"", ""),
        }
        for name, (data, what) in cases.items():
            p = self.path(name)
            with open(p, "wb") as f:
                f.write(data)
            with self.assertRaises(gstdtt.ModelError, msg=name) as cm:
                gstdtt.Model.load(p)
            self.assertIn(p, str(cm.exception))
            self.assertIn(what, str(cm.exception))
            self.assertIsInstance(cm.exception, gstdtt.Error)
            self.assertIsInstance(cm.exception, RuntimeError)
            with self.assertRaises(gstdtt.ModelError):
                gstdtt.Model.from_bytes(data, "bytes")
        with self.assertRaises(gstdtt.ModelError):
            gstdtt.Model.load(self.tmp.name)  # a folder


class Arrays(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.model, _ = trained_part_model()

    def test_bad_arrays_raise(self):
        m = self.model
        frame = scene(200, 200, [])
        with self.assertRaisesRegex(TypeError, "dtype uint8.*float32"):
            m.detect(frame.astype(np.float32))
        with self.assertRaisesRegex(TypeError, "numpy.ndarray.*list"):
            m.detect([[1, 2], [3, 4]])
        with self.assertRaisesRegex(TypeError, "dtype uint8"):
            m.detect(frame[:, :, 0] > 0)  # bool is for masks only
        with self.assertRaisesRegex(ValueError, "empty"):
            m.detect(np.zeros((0, 10, 3), np.uint8))
        with self.assertRaisesRegex(ValueError, "empty"):
            m.detect(np.zeros((0, 0), np.uint8))
        with self.assertRaisesRegex(ValueError, r"shape.*\(10, 10, 2\)"):
            m.detect(np.zeros((10, 10, 2), np.uint8))
        with self.assertRaisesRegex(ValueError, "shape"):
            m.detect(np.zeros((10, 10, 4), np.uint8))  # BGRA is for training only
        with self.assertRaisesRegex(ValueError, "shape"):
            m.detect(np.zeros(100, np.uint8))
        img, mask = part_image()
        t = gstdtt.Model()
        with self.assertRaisesRegex(ValueError, "mask is 80x80 but the image is 160x160"):
            t.train_image(img, mask[:80, :80], name="x")
        with self.assertRaisesRegex(ValueError, "mask.*shape"):
            t.train_image(img, np.dstack([mask] * 3), name="x")
        with self.assertRaisesRegex(TypeError, "mask.*dtype"):
            t.train_image(img, mask.astype(np.int32), name="x")
        with self.assertRaisesRegex(ValueError, "mask is empty"):
            t.train_image(img, np.zeros_like(mask), name="x")
        with self.assertRaisesRegex(ValueError, "no template"):
            t.train_image(np.zeros_like(img), mask, name="flat")
        with self.assertRaises(ValueError):
            t.train_image(img, mask, name="x", rotations=(10, 0, 5))
        with self.assertRaises(ValueError):
            t.train_image(img, mask, name="x", scales=(0, 1, 0.5))
        with self.assertRaises(ValueError):
            t.train_image(img, mask, name="x", rotations=(0, 360, 0))
        with self.assertRaises(ValueError):
            t.train_image(img, name="x")  # no mask, box or auto_mask
        with self.assertRaises(ValueError):
            t.train_image(img, mask, name="x", box=(0, 0, 10, 10))
        with self.assertRaises(ValueError):
            t.train_image(img, name="x", box=(100, 100, 100, 100))  # outside the image
        with self.assertRaises(ValueError):
            t.train_image(img, mask, name="")
        with self.assertRaises(TypeError):
            t.train_image(img, name="x", box="0,0,10,10")
        with self.assertRaises(TypeError):
            t.train_image(img, mask, name="x", rotations="0:90:5")
        self.assertEqual(t.num_templates, 0)  # failed trainings leave the model as it was
        self.assertEqual(t.objects, [])

    def test_contiguous_arrays_are_not_copied(self):
        frame = scene(200, 300, [])
        info = gstdtt._array_info(frame)
        self.assertFalse(info["copied"])
        self.assertEqual(info["data"], frame.ctypes.data)
        # A crop keeps its rows packed: used in place, with the parent's row step.
        crop = frame[10:150, 20:220]
        self.assertFalse(crop.flags["C_CONTIGUOUS"])
        info = gstdtt._array_info(crop)
        self.assertFalse(info["copied"])
        self.assertEqual(info["data"], crop.ctypes.data)
        self.assertEqual(info["step"], frame.strides[0])
        grey = np.ascontiguousarray(frame[:, :, 0])
        self.assertEqual(gstdtt._array_info(grey)["data"], grey.ctypes.data)

    def test_non_contiguous_arrays_are_copied(self):
        frame = scene(480, 640, [(300, 200)])
        for view in (frame[:, ::-1], frame[::2, ::2], frame[..., ::-1], np.asfortranarray(frame),
                     frame[::-1]):
            info = gstdtt._array_info(view)
            self.assertTrue(info["copied"])
            self.assertEqual(self.model.detect(view), self.model.detect(np.ascontiguousarray(view)))
        # The crop gives what its copy gives.
        crop = frame[100:400, 200:600]
        self.assertEqual(self.model.detect(crop), self.model.detect(crop.copy()))
        self.assertEqual(len(self.model.detect(crop)), 1)
        # Read-only arrays are fine: the engine only reads.
        ro = frame.copy()
        ro.setflags(write=False)
        self.assertEqual(self.model.detect(ro), self.model.detect(frame))


class Gil(unittest.TestCase):
    """The GIL is released while matching and training: a Python thread runs during the call.

    With a switch interval far longer than any call, the interpreter never takes the GIL from
    the calling thread by force, so the counter thread can run during a call only when the call
    releases the GIL itself: if it did not, the counter would stay exactly the same.
    """

    def run_with_counter(self, fn):
        count = [0]
        stop = threading.Event()

        def counter():
            while not stop.is_set():
                count[0] += 1
                time.sleep(0.0005)  # releases the GIL, so the caller gets it back at once

        old = sys.getswitchinterval()
        t = threading.Thread(target=counter)
        t.start()
        try:
            sys.setswitchinterval(1000.0)
            before = count[0]
            fn()
            after = count[0]
        finally:
            sys.setswitchinterval(old)
            stop.set()
            t.join()
        return after - before

    def test_detect_releases_the_gil(self):
        model, _ = trained_part_model(rotations=(-180, 180, 30))
        big = scene(2000, 3000, [(100 + 400 * i, 100 + 300 * i) for i in range(5)])
        ran = self.run_with_counter(lambda: model.detect(big))
        self.assertGreater(ran, 0, "no Python code ran while detect() worked: the GIL was held")

    def test_train_releases_the_gil(self):
        img, mask = part_image()
        model = gstdtt.Model()
        ran = self.run_with_counter(
            lambda: model.train_image(img, mask, name="p", rotations=(-180, 180, 2)))
        self.assertGreater(ran, 0, "no Python code ran while train_image() worked: the GIL was held")

    def test_threads_detect_and_train_one_model(self):
        model, _ = trained_part_model(rotations=(-30, 30, 15))
        frame = scene(480, 640, [(40, 60), (380, 250)])
        expected = model.detect(frame)
        errors = []

        def detect():
            try:
                for _ in range(5):
                    dets = model.detect(frame)
                    # Each call sees one whole model: before or after the training below.
                    if not dets or len(dets) < 2:
                        errors.append(dets)
            except Exception as e:  # pragma: no cover - reported below
                errors.append(e)

        threads = [threading.Thread(target=detect) for _ in range(3)]
        for t in threads:
            t.start()
        img, mask = part_image()
        model.train_image(img, mask, name="other", rotations=(0, 90, 45))
        for t in threads:
            t.join()
        self.assertEqual(errors, [])
        self.assertEqual(model.objects, ["part", "other"])
        self.assertEqual(len(model.detect(frame, objects="part")), len(expected))


class Evaluate(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.gt = os.path.join(cls.tmp.name, "gt.json")
        with open(cls.gt, "w") as f:
            json.dump({"images": [
                {"image": "a.png", "objects": [{"object": "part", "box": [10, 10, 100, 100]}]},
                {"image": "b.png", "objects": [{"object": "part", "box": [50, 50, 80, 40]}]},
            ]}, f)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_known_answer(self):
        # a.png: a false positive (90) ranked above the true one (50); b.png: found (70).
        lines = [
            {"image": "a.png", "detections": [
                {"object": "part", "score": 50.0, "box": [12, 11, 100, 98]},
                {"object": "part", "score": 90.0, "box": [300, 300, 60, 60]}]},
            {"image": "b.png", "detections": [
                {"object": "part", "score": 70.0, "box": [50, 50, 80, 40]}]},
        ]
        r = gstdtt.evaluate(self.gt, lines)
        self.assertEqual(r["images"], 2)
        self.assertEqual(r["gt_format"], "json")
        self.assertEqual(r["iou"], 0.5)
        part = r["objects"]["part"]
        self.assertEqual(part["gt"], 2)
        self.assertEqual(part["detections"], 3)
        # PR: 90 -> P 0, R 0; 70 -> P 1/2, R 1/2; 50 -> P 2/3, R 1. All-point AP = 1/2 * 2/3 + 1/2 * 2/3.
        self.assertAlmostEqual(part["ap50"], 2 / 3, places=3)
        self.assertAlmostEqual(part["best_f1"], 0.8, places=3)  # P 2/3, R 1
        self.assertAlmostEqual(part["fppi"], 0.5, places=3)     # 1 FP over 2 images
        self.assertIsNone(part["rot_err_median_deg"])           # no poses
        self.assertEqual(r["mean"]["gt"], 2)
        self.assertEqual(r["warnings"], [])
        # The same lines from a file, as dtt-eval reads them, give the same summary; the report
        # folder gets dtt-eval's files.
        p = os.path.join(self.tmp.name, "dets.jsonl")
        with open(p, "w") as f:
            f.write("".join(json.dumps(line) + "\n" for line in lines))
        out = os.path.join(self.tmp.name, "report")
        self.assertEqual(gstdtt.evaluate(self.gt, p, out=out), r)
        self.assertTrue(os.path.exists(os.path.join(out, "summary.json")))
        # IoU 0.57 (shifted by 15 px): true at 0.5, false at 0.7 and at iou=0.6.
        shifted = [{"image": "a.png", "detections": [{"object": "part", "score": 50, "box": [25, 25, 100, 100]}]}]
        r = gstdtt.evaluate(self.gt, shifted)
        self.assertEqual(r["images"], 1)
        self.assertEqual(r["objects"]["part"]["gt"], 1)  # only the images in the detections count
        self.assertEqual(r["objects"]["part"]["ap50"], 1.0)
        self.assertEqual(r["objects"]["part"]["ap70"], 0.0)
        self.assertEqual(r["objects"]["part"]["best_f1"], 1.0)
        self.assertEqual(gstdtt.evaluate(self.gt, shifted, iou=0.6)["objects"]["part"]["best_f1"], 0.0)

    def test_warnings_and_errors(self):
        r = gstdtt.evaluate(self.gt, [{"image": "c.png", "detections": []}])
        self.assertEqual(len(r["warnings"]), 1)
        self.assertIn("c.png", r["warnings"][0])
        with self.assertRaises(FileNotFoundError):
            gstdtt.evaluate(os.path.join(self.tmp.name, "missing.json"), [])
        with self.assertRaises(FileNotFoundError):
            gstdtt.evaluate(self.gt, os.path.join(self.tmp.name, "missing.jsonl"))
        with self.assertRaisesRegex(gstdtt.EvalError, "score"):
            gstdtt.evaluate(self.gt, [{"image": "a.png", "detections": [{"object": "part", "box": [1, 2, 3, 4]}]}])
        with self.assertRaisesRegex(gstdtt.EvalError, "already given"):
            gstdtt.evaluate(self.gt, [{"image": "a.png", "detections": []}] * 2)
        bad = os.path.join(self.tmp.name, "bad.json")
        with open(bad, "w") as f:
            f.write("{not json")
        with self.assertRaises(gstdtt.EvalError) as cm:
            gstdtt.evaluate(bad, [])
        self.assertIn(bad, str(cm.exception))
        with self.assertRaises(TypeError):
            gstdtt.evaluate(self.gt, {"image": "a.png"})
        with self.assertRaises(TypeError):
            gstdtt.evaluate(self.gt, [{"image": "a.png", "detections": [{"object": object()}]}])
        with self.assertRaises(ValueError):
            gstdtt.evaluate(self.gt, [], bbox="full")
        with self.assertRaises(ValueError):
            gstdtt.evaluate(self.gt, [], iou=0)


class RealData(unittest.TestCase):
    """sbm/case5 (a metal pin) and LM-O; FAIL when the data is missing."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def pin_model(self):
        train = gstdtt.imread(data_path(self, "sbm", "case5", "train.png"), "unchanged")
        self.assertEqual(train.shape[2], 4)  # BGRA: the alpha channel is the mask
        model = gstdtt.Model()
        stats = model.train_image(train, name="pin", auto_mask=True, rotations=(-180, 180, 10))
        self.assertGreater(stats["kept"], 20)
        # The same as an explicit mask from the alpha channel.
        explicit = gstdtt.Model()
        explicit.train_image(train, np.where(train[:, :, 3] > 127, 255, 0).astype(np.uint8), name="pin",
                             rotations=(-180, 180, 10))
        self.assertEqual(explicit.num_templates, model.num_templates)
        return model

    def test_detect_equals_dtt_detect(self):
        detect_tool = os.environ.get("DTT_DETECT")
        if not detect_tool or not os.access(detect_tool, os.X_OK):
            self.fail("DTT_DETECT must name the built tools/dtt-detect/dtt-detect (meson test sets it); "
                      f"got {detect_tool!r}")
        model = self.pin_model()
        model_path = os.path.join(self.tmp.name, "pin.dtt")
        model.save(model_path)
        test_dir = data_path(self, "sbm", "case5", "test")
        frames = sorted(f for f in os.listdir(test_dir) if f.endswith(".png"))[:3]
        self.assertEqual(len(frames), 3)
        paths = [os.path.join(test_dir, f) for f in frames]
        option_sets = [
            ([], {}),
            (["--threshold", "70", "--nms", "0.3", "--refine", "full", "--contour", "--nms-overlap", "rbox",
              "--threads", "2", "--max-detections", "5"],
             {"threshold": 70, "nms": 0.3, "refine": "full", "contour": True, "nms_overlap": "rbox",
              "threads": 2, "max_detections": 5}),
            (["--threshold", "70", "--max-per-object", "2"], {"threshold": 70, "max_per_object": 2}),
        ]
        total = 0
        for args, kw in option_sets:
            out = subprocess.run([detect_tool, "--model", model_path, *args, *paths], check=True,
                                 capture_output=True, text=True).stdout
            lines = [json.loads(line) for line in out.splitlines() if line.strip()]
            self.assertEqual([line["image"] for line in lines], paths)
            for line, path in zip(lines, paths):
                frame = gstdtt.imread(path)
                self.assertEqual((line["width"], line["height"]), (frame.shape[1], frame.shape[0]))
                mine = model.detect(frame, **kw)
                self.assertEqual(mine, line["detections"], f"{path} with {args}")
                total += len(mine)
        self.assertGreater(total, 3)  # the pins are found, so the comparison compares something

    @unittest.skipUnless(gstdtt.HAVE_MESH, "built without mesh support")
    def test_mesh_training_and_bop_evaluation(self):
        mesh = data_path(self, "lmo", "models", "obj_000001.ply")
        camera = data_path(self, "lmo", "camera.json")
        model = gstdtt.Model()
        stats = model.train_mesh(mesh, camera=camera, name="ape", subdivisions=0, elevation=(30, 90),
                                 distances=(700,))
        self.assertEqual(set(stats), {"views", "kept", "rejected_weak", "render_ms", "template_ms", "seconds"})
        self.assertGreater(stats["views"], 0)
        self.assertGreater(stats["kept"], 0)
        self.assertEqual(model.template_count("ape"), stats["kept"])
        self.assertAlmostEqual(model.camera["fx"], 572.4114, places=3)
        self.assertTrue(all(t["posed"] for t in model.templates()))
        self.assertEqual(model.sources["ape"], mesh)
        # A dict camera is the same camera.
        with open(camera) as f:
            cam = json.load(f)
        same = gstdtt.Model()
        same.train_mesh(mesh, camera=cam, name="ape", subdivisions=0, elevation=(30, 90), distances=(700,))
        self.assertEqual(same.to_bytes(), model.to_bytes())
        # Detections of posed templates carry their pose, and score against the BOP scene.
        scene_dir = data_path(self, "lmo", "test", "000002")
        rgb = os.path.join(scene_dir, "rgb")
        frame_name = sorted(os.listdir(rgb))[0]
        dets = model.detect(gstdtt.imread(os.path.join(rgb, frame_name)), threshold=60)
        for d in dets:
            self.assertEqual(d["object"], "ape")
            self.assertEqual(len(d["pose"]["R"]), 9)
            self.assertEqual(len(d["pose"]["t"]), 3)
        r = gstdtt.evaluate(scene_dir, [{"image": "rgb/" + frame_name, "detections": dets}])
        self.assertEqual(r["gt_format"], "bop")
        self.assertEqual(r["images"], 1)
        self.assertIn("ape", r["objects"])
        self.assertEqual(r["objects"]["ape"]["detections"], len(dets))
        self.assertEqual(r["objects"]["ape"]["gt"], 1)
        # Bad mesh inputs.
        with self.assertRaises(FileNotFoundError):
            model.train_mesh(os.path.join(self.tmp.name, "none.ply"), camera=camera, name="x")
        bad = os.path.join(self.tmp.name, "bad.ply")
        with open(bad, "w") as f:
            f.write("ply\nformat ascii 1.0\nelement vertex 1\nend_header\n")
        with self.assertRaises(gstdtt.MeshError) as cm:
            model.train_mesh(bad, camera=camera, name="x", subdivisions=0)
        self.assertIn(bad, str(cm.exception))
        with self.assertRaises(gstdtt.CameraError):
            model.train_mesh(mesh, camera={"fx": -1}, name="x", subdivisions=0)
        with self.assertRaises(ValueError):
            model.train_mesh(mesh, camera=camera, name="x", subdivisions=9)
        self.assertEqual(model.objects, ["ape"])

    @unittest.skipUnless(gstdtt.HAVE_MESH, "built without mesh support")
    def test_ranked_search_equals_dtt_detect(self):
        """The committed LM-O ranking network in front of mesh-learnt objects, as dtt-detect --rank."""
        detect_tool = os.environ.get("DTT_DETECT")
        if not detect_tool or not os.access(detect_tool, os.X_OK):
            self.fail(f"DTT_DETECT must name the built dtt-detect (meson test sets it); got {detect_tool!r}")
        net = os.path.join(SOURCE_ROOT, "models", "rank", "lmo-rank.json")
        camera = data_path(self, "lmo", "camera.json")
        model = gstdtt.Model()
        for obj_id, name in ((1, "ape"), (5, "can"), (9, "duck")):
            model.train_mesh(data_path(self, "lmo", "models", f"obj_{obj_id:06d}.ply"), camera=camera, name=name,
                             subdivisions=0, elevation=(30, 90), distances=(700,))
        model_path = os.path.join(self.tmp.name, "lmo3.dtt")
        model.save(model_path)
        frame_path = data_path(self, "lmo", "test", "000002", "rgb", "000017.png")
        frame = gstdtt.imread(frame_path)
        ranker = gstdtt.Ranker(net)
        ranking = ranker.rank(frame, model.objects)
        self.assertEqual(sorted(r["object"] for r in ranking), ["ape", "can", "duck"])
        self.assertAlmostEqual(sum(r["score"] for r in ranking), 1.0, places=4)
        for search, confidence in (("ranked", 0.7), ("first-match", 0.7), ("first-match", 0), ("first-match", 1)):
            out = subprocess.run([detect_tool, "--model", model_path, "--rank", net, "--search", search,
                                  "--top-k", "2", "--threshold", "70", "--rank-confidence", str(confidence),
                                  frame_path], check=True, capture_output=True, text=True).stdout
            line = json.loads(out)
            self.assertEqual(line["ranking"], ranking[:2])
            mine = model.detect(frame, ranker=ranker, search=search, top_k=2, threshold=70,
                                rank_confidence=confidence)
            self.assertEqual(mine, line["detections"], (search, confidence))
            self.assertTrue({d["object"] for d in mine} <= {r["object"] for r in ranking[:2]})
        # Verification after NMS, as dtt-detect --verify; weight 0 changes nothing.
        out = subprocess.run([detect_tool, "--model", model_path, "--verify", net, "--verify-weight", "3",
                              "--threshold", "70", frame_path], check=True, capture_output=True, text=True).stdout
        verified = model.detect(frame, verify=ranker, verify_weight=3, threshold=70)
        self.assertEqual(verified, json.loads(out)["detections"])
        plain = model.detect(frame, threshold=70)
        self.assertEqual(model.detect(frame, verify=ranker, verify_weight=0, threshold=70), plain)
        self.assertLessEqual(len(verified), len(plain))
        self.assertTrue(all(d["score"] >= 70 for d in verified))
        with self.assertRaises(ValueError):
            model.detect(frame, verify=ranker, verify_weight=-1)
        with self.assertRaises(FileNotFoundError):
            gstdtt.Ranker(os.path.join(self.tmp.name, "none.json"))
        bad = os.path.join(self.tmp.name, "bad-rank.json")
        with open(bad, "w") as f:
            f.write("{}")
        with self.assertRaises(gstdtt.RankerError) as cm:
            gstdtt.Ranker(bad)
        self.assertIn(bad, str(cm.exception))

    def test_mesh_support_is_reported(self):
        if not gstdtt.HAVE_MESH:
            with self.assertRaisesRegex(ValueError, "mesh"):
                gstdtt.Model().train_mesh("x.ply", camera={}, name="x")

    def test_imread(self):
        p = data_path(self, "sbm", "case5", "train.png")
        self.assertEqual(gstdtt.imread(p).shape, (183, 300, 3))
        self.assertEqual(gstdtt.imread(p, "gray").shape, (183, 300))
        self.assertEqual(gstdtt.imread(p, "unchanged").dtype, np.uint8)
        with self.assertRaises(FileNotFoundError):
            gstdtt.imread(os.path.join(self.tmp.name, "none.png"))
        txt = os.path.join(self.tmp.name, "text.png")
        with open(txt, "w") as f:
            f.write("not an image")
        with self.assertRaisesRegex(ValueError, "cannot read the image"):
            gstdtt.imread(txt)
        with self.assertRaises(ValueError):
            gstdtt.imread(p, "colour")


if __name__ == "__main__":
    unittest.main()
