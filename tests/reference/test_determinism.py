"""One thread: the whole detector is bitwise repeatable (the parity oracle must be)."""
import os
import tempfile
import unittest

import numpy as np
import torch

import refcase
from epref.detector import Detector, DetectorConfig
from epref.dump import Dumper


class Repeatable(unittest.TestCase):
    def test_two_runs_identical(self):
        torch.set_num_threads(1)
        g = torch.Generator().manual_seed(0)
        # a floor and two walls, 1 cm-ish sampling, 6000 points
        u = torch.rand(6000, 2, generator=g) * 3
        side = torch.randint(0, 3, (6000,), generator=g)
        pts = torch.zeros(6000, 3)
        pts[side == 0] = torch.stack([u[:, 0], u[:, 1], torch.zeros(6000)], 1)[side == 0]
        pts[side == 1] = torch.stack([u[:, 0], torch.zeros(6000), u[:, 1]], 1)[side == 1]
        pts[side == 2] = torch.stack([torch.zeros(6000), u[:, 0], u[:, 1]], 1)[side == 2]
        maps = [torch.randn(2, 8 << l, 120 >> l, 120 >> l, generator=g) for l in range(4)]
        proj = torch.eye(4).repeat(2, 1, 1)
        proj[:, 0, 2] = proj[:, 1, 2] = 240.0
        proj[:, 0, 0] = proj[:, 1, 1] = 300.0
        scale = torch.ones(2, 1, 2)
        det = Detector(refcase.tiny_state_dict(2), DetectorConfig(mode="continuous"))
        with tempfile.TemporaryDirectory() as tmp, torch.no_grad():
            da, db = os.path.join(tmp, "a"), os.path.join(tmp, "b")
            det.run(pts, maps, proj, scale, Dumper(da))
            det.run(pts.clone(), [m.clone() for m in maps], proj.clone(), scale.clone(), Dumper(db))
            names = sorted(os.listdir(da))
            self.assertEqual(names, sorted(os.listdir(db)))
            self.assertIn("head_level0_cls.npy", names)
            for n in names:
                np.testing.assert_array_equal(np.load(os.path.join(da, n)),
                                              np.load(os.path.join(db, n)), err_msg=n)


if __name__ == "__main__":
    refcase.main()
