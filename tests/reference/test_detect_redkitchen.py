"""The reference runs the detector on 10 real views of 7scenes-redkitchen (tiny widths, random
checkpoint, multi-view mode) and dumps every tensor under the names of docs/dump-names.md."""
import json
import os
import tempfile
import unittest

import numpy as np
import torch

import refcase

SCENE = refcase.data_path("7scenes-redkitchen")
LEVELS = 4


def load(d, name):
    return np.load(os.path.join(d, name + ".npy"))


@unittest.skipUnless(SCENE, "shared data absent")
class Redkitchen(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dump = os.path.join(cls.tmp.name, "dump")
        cls.out = os.path.join(cls.tmp.name, "out.jsonl")
        ckpt = refcase.tiny_checkpoint(cls.tmp.name)
        cls.names = torch.load(ckpt)["meta"]["dataset_meta"]["classes"]
        cls.proc = refcase.run_tool("detect.py", "--checkpoint", ckpt, "--source", "frames:" + SCENE,
                                    "--mode", "multiview", "--every", "10", "--max-frames", "10",
                                    "--dump", cls.dump, "--out", cls.out)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_cli_and_jsonl(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        with open(self.out) as f:
            lines = [json.loads(l) for l in f]
        self.assertEqual(len(lines), 1)                     # one answer in multi-view mode
        a = lines[0]
        self.assertEqual(a["frame"], 90)                    # the last view's source index
        self.assertIsNone(a["timestamp"])
        self.assertGreater(len(a["boxes"]), 0)
        labels = load(self.dump, "labels")
        self.assertEqual(len(a["boxes"]), len(labels))
        b = a["boxes"][0]
        self.assertEqual(set(b), {"center", "size", "euler_zxy", "label", "label_id", "score"})
        self.assertEqual(len(self.names), 284)
        self.assertTrue(all(box["label"] == self.names[box["label_id"]] for box in a["boxes"]))
        self.assertTrue(all(box["euler_zxy"][1:] == [0.0, 0.0] for box in a["boxes"]))

    def test_views_dumped_once(self):
        views = sorted(os.listdir(os.path.join(self.dump, "views")))
        self.assertEqual(views, [f"view_{i:06d}" for i in range(0, 100, 10)])
        d = os.path.join(self.dump, "views", views[0])
        self.assertEqual(load(d, "image_input").shape, (3, 480, 480))
        for l, (c, s) in enumerate(((8, 120), (16, 60), (32, 30), (64, 15))):
            self.assertEqual(load(d, f"image_level{l}").shape, (c, s, s))
        self.assertEqual(load(d, "projection").shape, (4, 4))
        np.testing.assert_array_equal(load(d, "scale_factor"), [0.75, 1.0])

    def test_input_and_backbone(self):
        d = self.dump
        pts = load(d, "points")
        self.assertEqual((pts.dtype, pts.shape), (np.float32, (100000, 3)))   # 10 x 10 000
        coords = load(d, "input_coords")
        self.assertEqual(coords.dtype, np.int32)
        want = np.floor(pts / np.float32(0.01)).astype(np.int32)
        _, first = np.unique(want, axis=0, return_index=True)
        np.testing.assert_array_equal(coords, want[np.sort(first)])
        np.testing.assert_array_equal(load(d, "input_feats"), pts[np.sort(first)])
        for l in range(LEVELS):
            c = load(d, f"sparse_level{l}_coords")
            f = load(d, f"sparse_level{l}_feats")
            img = load(d, f"image_level{l}_feats")
            n = load(d, f"image_level{l}_count")
            fused = load(d, f"fused_level{l}_feats")
            self.assertEqual(c.dtype, np.int32)
            self.assertEqual((c % (8 << l)).max(), 0)                      # stride 8 * 2^l
            self.assertEqual(len(np.unique(c, axis=0)), len(c))
            self.assertEqual((f.shape[1], img.shape[1]), (8 << l, 8 << l))
            self.assertEqual(len({len(c), len(f), len(img), len(n), len(fused)}), 1)
            np.testing.assert_array_equal(fused, np.concatenate([f, img], axis=1))
            self.assertTrue(np.all(n <= 10) and n.max() > 0)
            self.assertTrue(np.all(img[n == 0] == 0))
            self.assertTrue(np.isfinite(fused).all())

    def test_head(self):
        d = self.dump
        for l in range(LEVELS):
            c = load(d, f"head_level{l}_coords")
            n = len(c)
            self.assertEqual((c % (8 << l)).max(), 0)
            self.assertEqual(load(d, f"head_level{l}_center").shape, (n, 1))
            self.assertEqual(load(d, f"head_level{l}_reg").shape, (n, 12))
            self.assertEqual(load(d, f"head_level{l}_cls").shape, (n, 284))
            self.assertEqual(load(d, f"head_level{l}_out_feats").shape, (n, 16))
            if l == LEVELS - 1:
                np.testing.assert_array_equal(c, load(d, f"sparse_level{l}_coords"))
                continue
            union = load(d, f"head_level{l}_union_coords")
            keep = load(d, f"head_level{l}_keep").astype(bool)
            np.testing.assert_array_equal(c, union[keep])
            self.assertLessEqual(keep.sum(), 100000)
            sparse = load(d, f"sparse_level{l}_coords")
            np.testing.assert_array_equal(union[:len(sparse)], sparse)      # backbone rows first
            up = load(d, f"head_level{l}_up_coords")
            self.assertEqual(len(up), 8 * len(load(d, f"head_level{l + 1}_coords")))
            self.assertEqual(len(load(d, f"head_level{l}_prune_score")), len(union))

    def test_candidates_and_boxes(self):
        d = self.dump
        boxes, scores = load(d, "prenms_boxes"), load(d, "prenms_scores")
        level = load(d, "prenms_level")
        self.assertEqual(boxes.shape[1], 9)
        self.assertEqual(scores.shape, (len(boxes), 284))
        self.assertTrue(all((level == l).sum() <= 1000 for l in range(LEVELS)))
        idx, labels, final = load(d, "candidate_index"), load(d, "labels"), load(d, "boxes")
        np.testing.assert_array_equal(load(d, "boxes_unzeroed"), boxes[idx])
        np.testing.assert_array_equal(final[:, :7], boxes[idx, :7])
        self.assertTrue(np.all(final[:, 7:] == 0))
        np.testing.assert_array_equal(load(d, "scores"), scores[idx, labels])
        self.assertTrue(np.all(load(d, "scores") > np.float32(0.01)))
        self.assertTrue(np.all(np.diff(labels) >= 0))                      # by class
        self.assertTrue(np.isfinite(final).all())

    def test_random_checkpoint_keeps_activations_order_one(self):
        # tools/make_random_checkpoint.py: O(1) activations through the 2D and sparse
        # backbones, the fusion and the head; a moderate number of boxes, all finite
        from dump_stats import dump_stats
        s = dump_stats(self.dump)
        self.assertTrue(s["finite"])
        for name, v in s["rms"].items():
            if name.endswith(("_center", "_cls_dev")):
                self.assertTrue(0.02 < v < 1.0, f"{name} rms {v}")
            else:
                self.assertTrue(0.2 < v < 4.0, f"{name} rms {v}")
        self.assertTrue(200 <= s["boxes"] <= 20000, s["boxes"])
        self.assertLess(s["pairs_above_threshold"], 0.1 * 284 * s["candidates"])


if __name__ == "__main__":
    refcase.main()
