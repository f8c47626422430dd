"""frames: layout discovery and the z-up axis alignment rule (tools/reference/NOTES.md 1)."""
import os
import tempfile
import unittest

import numpy as np

import refcase
from epref import frames_source
from epref.depth_points import read_depth, stride_sample, view_points

REDKITCHEN_A = np.array([[0.999863, 0.013996, -0.008875, 0.342811],
                         [0.013996, -0.426402, 0.904426, -0.256437],
                         [0.008875, -0.904426, -0.426539, 1.502391],
                         [0, 0, 0, 1]])


class UpRotation(unittest.TestCase):
    def test_takes_up_to_z(self):
        for g in ([0, 0, -1], [0, 0, 1], [1, 0, 0], [-0.0089, 0.9044, 0.4265], [0.3, -0.2, 0.9]):
            r = frames_source.up_rotation(g)
            up = -np.asarray(g, float) / np.linalg.norm(g)
            np.testing.assert_allclose(r @ up, [0, 0, 1], atol=1e-12)
            np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
            self.assertAlmostEqual(np.linalg.det(r), 1.0, places=12)

    def test_smallest_rotation_keeps_the_axis(self):
        # The rotation axis is u x e_z, so a vector along it is unchanged.
        g = np.array([0.3, -0.2, -0.9])
        r = frames_source.up_rotation(g)
        axis = np.cross(-g / np.linalg.norm(g), [0, 0, 1])
        np.testing.assert_allclose(r @ axis, axis, atol=1e-12)
        np.testing.assert_array_equal(frames_source.up_rotation([0, 0, -2]), np.eye(3))
        np.testing.assert_array_equal(frames_source.up_rotation([0, 0, 3]), np.diag([1., -1., -1.]))


class Parsing(unittest.TestCase):
    def test_tabs_spaces_and_line_breaks(self):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "k.txt")
            with open(p, "w") as f:
                f.write(" 5.7e+02\t 0\t 320\t\n0 570\n 240 0 0 1\n")
            np.testing.assert_array_equal(frames_source.read_matrix(p, 3, 3),
                                          [[570, 0, 320], [0, 570, 240], [0, 0, 1]])
            with open(p, "w") as f:
                f.write("1 2 3")
            with self.assertRaises(frames_source.FramesError):
                frames_source.read_matrix(p, 3, 3)

    def test_flat_wins_over_seq_and_jpg_over_png(self):
        with tempfile.TemporaryDirectory() as d:
            os.mkdir(os.path.join(d, "seq-02"))
            os.mkdir(os.path.join(d, "seq-01"))
            for folder, idx in (("seq-02", 3), ("seq-01", 10), ("seq-01", 2)):
                for ext in ("color.png", "depth.png", "pose.txt"):
                    open(os.path.join(d, folder, f"frame-{idx:06d}.{ext}"), "w").close()
            got = [os.path.relpath(c, d) for c, _, _ in frames_source.discover_frames(d)]
            self.assertEqual(got, ["seq-01/frame-000002.color.png", "seq-01/frame-000010.color.png",
                                   "seq-02/frame-000003.color.png"])
            for ext in ("color.jpg", "color.png", "depth.png", "pose.txt"):
                open(os.path.join(d, f"frame-000007.{ext}"), "w").close()
            got = [os.path.relpath(c, d) for c, _, _ in frames_source.discover_frames(d)]
            self.assertEqual(got, ["frame-000007.color.jpg"])
            os.remove(os.path.join(d, "frame-000007.pose.txt"))
            with self.assertRaises(frames_source.FramesError):
                frames_source.discover_frames(d)


class Sampling(unittest.TestCase):
    def test_stride_rule(self):
        np.testing.assert_array_equal(stride_sample(5, 10), np.arange(5))
        np.testing.assert_array_equal(stride_sample(10, 4), [0, 2, 5, 7])
        s = stride_sample(273943, 10000)
        self.assertEqual(len(s), 10000)
        self.assertEqual(s[1], 27)
        self.assertEqual(s[-1], (9999 * 273943) // 10000)


@unittest.skipUnless(refcase.data_path("7scenes-redkitchen"), "shared data absent")
class RealSequences(unittest.TestCase):
    def test_redkitchen_alignment(self):
        scene = frames_source.read_frames_dir(refcase.data_path("7scenes-redkitchen"))
        self.assertEqual(len(scene.views), 100)
        np.testing.assert_allclose(scene.axis_align, REDKITCHEN_A, atol=1e-6)
        first = scene.axis_align @ scene.views[0].cam2global
        np.testing.assert_allclose(first[:2, 3], [0, 0], atol=1e-12)
        v = scene.views[0]
        pts = view_points(read_depth(v.depth, scene.depth_invalid), scene.depth_shift,
                          v.depth_cam2img, scene.axis_align, v.cam2global)
        self.assertEqual(pts.dtype, np.float32)
        self.assertGreater(float(np.percentile(pts[:, 2], 1)), -0.01)   # floor near z = 0
        self.assertLess(float(pts[:, 2].max()), 2.5)

    @unittest.skipUnless(refcase.data_path("sun3d-mit_76_studyroom"), "shared data absent")
    def test_sun3d_seq_folders_no_gravity(self):
        scene = frames_source.read_frames_dir(refcase.data_path("sun3d-mit_76_studyroom"))
        self.assertEqual([os.path.basename(v.image) for v in scene.views],
                         [f"frame-{i:06d}.color.png" for i in (0, 1, 2, 116, 422)])
        np.testing.assert_array_equal(scene.axis_align, np.eye(4))
        self.assertAlmostEqual(scene.views[0].cam2img[0, 0], 570.342205)


if __name__ == "__main__":
    refcase.main()
