"""Image preprocessing: cv2 INTER_LINEAR resize of uint8 BGR to 480x480, BGR->RGB, mean/std."""
import unittest

import cv2
import numpy as np

import refcase  # noqa: F401
from epref.image_input import preprocess


class Preprocess(unittest.TestCase):
    def test_constant_image(self):
        bgr = np.zeros((480, 640, 3), dtype=np.uint8)
        bgr[:] = (10, 20, 200)                                   # B, G, R
        x, scale = preprocess(bgr)
        self.assertEqual(tuple(x.shape), (3, 480, 480))
        self.assertEqual(scale.tolist(), [0.75, 1.0])
        np.testing.assert_allclose(x[:, 5, 7].numpy(),
                                   [(200 - 123.675) / 58.395, (20 - 116.28) / 57.12,
                                    (10 - 103.53) / 57.375], rtol=1e-6)

    def test_resize_is_cv2_bilinear_on_uint8(self):
        rng = np.random.default_rng(0)
        bgr = rng.integers(0, 256, (300, 500, 3), dtype=np.uint8)
        x, scale = preprocess(bgr)
        ref = cv2.resize(bgr, (480, 480), interpolation=cv2.INTER_LINEAR)
        rgb = (x.numpy().transpose(1, 2, 0) * np.array([58.395, 57.12, 57.375], np.float32)
               + np.array([123.675, 116.28, 103.53], np.float32))
        np.testing.assert_allclose(rgb, ref[:, :, ::-1].astype(np.float32), atol=1e-4)
        np.testing.assert_allclose(scale.numpy(), [480 / 500, 480 / 300])


if __name__ == "__main__":
    refcase.main()
