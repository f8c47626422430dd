"""Rotated BEV IoU and per-class NMS against hand cases and exact rational clipping."""
import math
import unittest
from fractions import Fraction

import numpy as np

import refcase  # noqa: F401
from epref.bev_nms import bev_iou, intersection_area, multiclass_nms, rect_corners


def exact_area(a, b):
    """Sutherland-Hodgman in exact rationals on the float corners (independent check)."""
    pa = [tuple(Fraction(float(v)) for v in c) for c in rect_corners(np.array([a]))[0]]
    pb = [tuple(Fraction(float(v)) for v in c) for c in rect_corners(np.array([b]))[0]]
    out = pa
    for i in range(4):
        p, q = pb[i], pb[(i + 1) % 4]
        side = lambda r: (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])  # noqa
        inp, out = out, []
        for j in range(len(inp)):
            c, d = inp[j], inp[(j + 1) % len(inp)]
            sc, sd = side(c), side(d)
            if sc >= 0:
                out.append(c)
            if (sc >= 0) != (sd >= 0):
                t = sc / (sc - sd)
                out.append((c[0] + t * (d[0] - c[0]), c[1] + t * (d[1] - c[1])))
        if not out:
            return 0.0
    n = len(out)
    return float(abs(sum(out[k][0] * out[(k + 1) % n][1] - out[(k + 1) % n][0] * out[k][1]
                         for k in range(n))) / 2)


def box7(x, y, dx, dy, yaw):
    return [x, y, 0.0, dx, dy, 1.0, yaw]


class Iou(unittest.TestCase):
    def iou(self, a, b):
        return float(bev_iou(np.array([a]), np.array([b]))[0])

    def test_hand_cases(self):
        self.assertAlmostEqual(self.iou([0, 0, 1, 1, 0], [0, 0, 1, 1, 0]), 1.0, places=12)
        self.assertAlmostEqual(self.iou([0, 0, 1, 1, 0], [0.5, 0, 1, 1, 0]), 1 / 3, places=12)
        octagon = 2 * (math.sqrt(2) - 1)
        self.assertAlmostEqual(self.iou([0, 0, 1, 1, 0], [0, 0, 1, 1, math.pi / 4]),
                               octagon / (2 - octagon), places=12)
        self.assertEqual(self.iou([0, 0, 1, 1, 0], [3, 0, 1, 1, 0.3]), 0.0)
        self.assertAlmostEqual(self.iou([0, 0, 2, 2, 0.7], [0, 0, 1, 1, 0.7]), 0.25, places=12)
        self.assertAlmostEqual(self.iou([0, 0, 2, 1, 0], [0, 0, 2, 1, math.pi / 2]), 1 / 3, places=12)
        self.assertAlmostEqual(self.iou([0, 0, 2, 1, 0.3], [0, 0, 2, 1, 0.3 + math.pi]), 1.0, places=12)
        self.assertEqual(self.iou([0, 0, 1, 1, 0], [1, 0, 1, 1, 0]), 0.0)          # touching

    def test_against_exact_clipping(self):
        rng = np.random.default_rng(3)
        n = 300
        a = np.c_[rng.uniform(-1, 1, (n, 2)), rng.uniform(0.1, 2, (n, 2)), rng.uniform(-4, 4, n)]
        b = np.c_[rng.uniform(-1, 1, (n, 2)), rng.uniform(0.1, 2, (n, 2)), rng.uniform(-4, 4, n)]
        b[:50, 4] = a[:50, 4]                      # parallel edges
        b[50:80] = a[50:80]                        # identical
        got = intersection_area(a, b)
        want = np.array([exact_area(x, y) for x, y in zip(a, b)])
        np.testing.assert_allclose(got, want, atol=1e-12)


class Nms(unittest.TestCase):
    def test_greedy_chain_and_strict_threshold(self):
        # IoU(A,B) = 0.6, IoU(B,C) = 0.6, IoU(A,C) < 0.5: B is suppressed, so C survives.
        a, b, c = box7(0, 0, 4, 1, 0), box7(1, 0, 4, 1, 0), box7(2, 0, 4, 1, 0)
        self.assertAlmostEqual(float(bev_iou(np.array([[0, 0, 4, 1, 0]]), np.array([[1, 0, 4, 1, 0]]))[0]), 0.6)
        scores = np.array([[0.9], [0.8], [0.7]], dtype=np.float32)
        idx, lab, sc = multiclass_nms(np.array([a, b, c]), scores)
        self.assertEqual(idx.tolist(), [0, 2])
        # exactly 0.5 is not suppressed (strict >): 3x1 boxes one apart, 2 / 4
        d, e = box7(0, 0, 3, 1, 0), box7(1, 0, 3, 1, 0)
        idx, _, _ = multiclass_nms(np.array([d, e]), np.array([[0.5], [0.6]], dtype=np.float32))
        self.assertEqual(idx.tolist(), [1, 0])
        idx, _, _ = multiclass_nms(np.array([d, box7(0.999, 0, 3, 1, 0)]),
                                   np.array([[0.5], [0.6]], dtype=np.float32))
        self.assertEqual(idx.tolist(), [1])

    def test_classes_threshold_and_order(self):
        boxes = np.array([box7(0, 0, 1, 1, 0), box7(0.05, 0, 1, 1, 0), box7(5, 5, 1, 1, 0)])
        scores = np.array([[0.3, 0.01, 0.2],
                           [0.4, 0.5, 0.0],
                           [0.3, 0.02, 0.0]], dtype=np.float32)
        idx, lab, sc = multiclass_nms(boxes, scores)
        # class 0: 1 (0.4) suppresses 0; 2 (0.3) kept. class 1: 0.01 is not > 0.01; 1 then 2.
        # class 2: only box 0.
        self.assertEqual(list(zip(idx.tolist(), lab.tolist())),
                         [(1, 0), (2, 0), (1, 1), (2, 1), (0, 2)])
        np.testing.assert_array_equal(sc, np.array([0.4, 0.3, 0.5, 0.02, 0.2], dtype=np.float32))
        # ties: the lower candidate first, and it suppresses the other
        idx, _, _ = multiclass_nms(boxes[:2], np.array([[0.3], [0.3]], dtype=np.float32))
        self.assertEqual(idx.tolist(), [0])

    def test_matches_brute_force(self):
        rng = np.random.default_rng(5)
        m, c = 300, 6
        boxes = np.c_[rng.uniform(0, 4, (m, 2)), np.zeros(m), rng.uniform(0.3, 1.5, (m, 2)),
                      np.ones(m), rng.uniform(-3, 3, m)]
        scores = rng.uniform(0, 0.05, (m, c)).astype(np.float32)
        idx, lab, _ = multiclass_nms(boxes, scores)
        want = []
        for k in range(c):
            ids = [i for i in np.argsort(-scores[:, k].astype(np.float64), kind="stable")
                   if scores[i, k] > np.float32(0.01)]
            alive = list(ids)
            while alive:
                i = alive.pop(0)
                want.append((i, k))
                if alive:
                    ious = bev_iou(np.repeat(boxes[[i]][:, [0, 1, 3, 4, 6]], len(alive), 0),
                                   boxes[alive][:, [0, 1, 3, 4, 6]])
                    alive = [j for j, v in zip(alive, ious) if not v > 0.5]
        self.assertEqual(list(zip(idx.tolist(), lab.tolist())), want)


if __name__ == "__main__":
    refcase.main()
