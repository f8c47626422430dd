"""The scene manifest reader (docs/scene-manifest.md): defaults, overrides and refusals."""
import json
import os
import tempfile
import unittest

import numpy as np

import refcase  # noqa: F401
from epref.manifest import ManifestError, read_manifest
from epref.sources import open_source

K3 = [[585, 0, 320], [0, 585, 240], [0, 0, 1]]


class Manifest(unittest.TestCase):
    def write(self, doc):
        path = os.path.join(self.tmp.name, "m.json")
        with open(path, "w") as f:
            json.dump(doc, f)
        return path

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.doc = {"format": "embodied-scene-manifest", "version": 1, "depth_shift": 1000,
                    "cam2img": K3,
                    "views": [{"image": "a.jpg", "depth": "a.png", "cam2global": np.eye(4).tolist(),
                               "timestamp": 1.0},
                              {"image": "b.jpg", "depth": "b.png", "cam2global": np.eye(4).tolist(),
                               "cam2img": np.diag([500, 500, 1, 1]).tolist(),
                               "depth_cam2img": K3, "points": "p/b.npy", "timestamp": 1.0}]}

    def tearDown(self):
        self.tmp.cleanup()

    def test_defaults_and_overrides(self):
        s = open_source("manifest:" + self.write(self.doc))
        self.assertEqual(s.name, "m")
        np.testing.assert_array_equal(s.axis_align, np.eye(4))
        v0, v1 = s.views
        self.assertEqual(v0.cam2img.shape, (4, 4))                 # 3x3 padded
        np.testing.assert_array_equal(v0.depth_cam2img, v0.cam2img)  # depth defaults to colour
        self.assertEqual(v1.cam2img[0, 0], 500)                    # per view wins
        self.assertEqual(v1.depth_cam2img[0, 0], 585)
        self.assertEqual(v0.image, os.path.join(self.tmp.name, "a.jpg"))   # relative to manifest
        self.assertEqual(v1.points, os.path.join(self.tmp.name, "p", "b.npy"))
        self.assertIsNone(s.points)
        self.assertEqual([v.source_index for v in s.views], [0, 1])

    def test_refusals(self):
        cases = [("format", lambda d: d.update(format="other")),
                 ("version", lambda d: d.update(version=2)),
                 ("depth_shift", lambda d: d.pop("depth_shift")),
                 ("cam2global", lambda d: d["views"][0].pop("cam2global")),
                 ("cam2img", lambda d: (d.pop("cam2img"), d["views"][1].pop("cam2img"))),
                 ("backwards", lambda d: d["views"][1].update(timestamp=0.5)),
                 ("matrix", lambda d: d["views"][0].update(cam2global=[[1, 0], [0, 1]])),
                 ("no views", lambda d: d.update(views=[]))]
        for what, change in cases:
            doc = json.loads(json.dumps(self.doc))
            change(doc)
            with self.assertRaises(ManifestError, msg=what):
                read_manifest(self.write(doc))


if __name__ == "__main__":
    refcase.main()
