"""Continuous mode on a manifest with explicit points written by make_manifest.py from the
frames: source: the same inputs as the frames: source, one answer and dump folder per frame."""
import json
import os
import tempfile
import unittest

import numpy as np
import torch

import refcase
from epref.checkpoint import load_checkpoint
from epref.detector import Detector, DetectorConfig
from epref.fusion import projection_matrices
from epref.jsonl import answer_record
from epref.pipeline import multiview_cloud, run_source, view_cloud
from epref.sources import open_source

SCENE = refcase.data_path("7scenes-redkitchen")


@unittest.skipUnless(SCENE, "shared data absent")
class Continuous(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.set_num_threads(1)
        cls.tmp = tempfile.TemporaryDirectory()
        cls.ckpt = refcase.tiny_checkpoint(cls.tmp.name, seed=1)
        cls.mdir = os.path.join(cls.tmp.name, "scene")
        cls.proc = refcase.run_tool("make_manifest.py", "--source", "frames:" + SCENE, "--out",
                                    cls.mdir, "--every", "30", "--max-frames", "3")
        cls.frames = open_source("frames:" + SCENE).select(30, 3)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def manifest(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        return open_source("manifest:" + os.path.join(self.mdir, "manifest.json"))

    def test_manifest_gives_the_same_inputs(self):
        m = self.manifest()
        self.assertEqual(len(m.views), 3)
        np.testing.assert_array_equal(m.axis_align, self.frames.axis_align)
        np.testing.assert_array_equal(projection_matrices(m.views, m.axis_align),
                                      projection_matrices(self.frames.views, self.frames.axis_align))
        for a, b in zip(m.views, self.frames.views):
            np.testing.assert_array_equal(view_cloud(m, a), view_cloud(self.frames, b))
            self.assertEqual(os.path.realpath(a.image), os.path.realpath(b.image))
        np.testing.assert_array_equal(multiview_cloud(m), multiview_cloud(self.frames))

    def test_one_answer_per_frame(self):
        m = self.manifest()
        sd, names = load_checkpoint(self.ckpt)
        det = Detector(sd, DetectorConfig(mode="continuous"))
        dump = os.path.join(self.tmp.name, "dump")
        with torch.no_grad():
            answers = list(run_source(m, det, dump))
        self.assertEqual([a.frame for a in answers], [0, 1, 2])
        self.assertEqual(sorted(os.listdir(dump)),
                         ["frame_000000", "frame_000001", "frame_000002", "views"])
        prev = None
        for k, a in enumerate(answers):
            d = os.path.join(dump, f"frame_{k:06d}")
            pts = np.load(os.path.join(d, "points.npy"))
            self.assertEqual(len(pts), 10000 * (k + 1))          # frames 0..k, no cap
            if prev is not None:
                np.testing.assert_array_equal(pts[:len(prev)], prev)
            prev = pts
            count = np.load(os.path.join(d, "image_level0_count.npy"))
            self.assertLessEqual(int(count.max()), k + 1)        # views 0..k only
            for l in range(3):
                keep = np.load(os.path.join(d, f"head_level{l}_keep.npy"))
                self.assertLessEqual(int(keep.sum()), 20000)     # continuous prune budget
            rec = json.loads(json.dumps(answer_record(a, names)))
            self.assertEqual(rec["frame"], k)
            self.assertEqual(len(rec["boxes"]), len(np.load(os.path.join(d, "labels.npy"))))
        # level 0 was pruned to the budget at least once (the 20 000 cap is exercised)
        last = os.path.join(dump, "frame_000002")
        self.assertEqual(int(np.load(os.path.join(last, "head_level0_keep.npy")).sum()), 20000)


if __name__ == "__main__":
    refcase.main()
