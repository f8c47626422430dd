"""Writes what Python's cv2 makes of an image, for the bit-exactness test of ops/image_resize.

usage: cv2_resize_expected.py SOURCE OUT_DIR WxH...
SOURCE is an image file (decoded as cv2.imread does, BGR) or an HxWx3 uint8 .npy. Writes
OUT_DIR/src.npy (the decoded source) and OUT_DIR/resized_WxH.npy for each size, made the way the
official pipeline resizes (mmcv imresize: cv2.resize, INTER_LINEAR). Exits 77 when cv2 or numpy
is missing, so the test can skip.
"""
import os
import sys

try:
    import cv2
    import numpy as np
except ImportError:
    sys.exit(77)


def main():
    if len(sys.argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    source, out_dir, sizes = sys.argv[1], sys.argv[2], sys.argv[3:]
    if source.endswith(".npy"):
        img = np.load(source)
    else:
        img = cv2.imread(source, cv2.IMREAD_COLOR)
    if img is None or img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        print(f"cannot read a BGR uint8 image from {source}", file=sys.stderr)
        return 2
    np.save(os.path.join(out_dir, "src.npy"), np.ascontiguousarray(img))
    for size in sizes:
        w, h = (int(v) for v in size.split("x"))
        out = cv2.resize(img, (w, h), interpolation=cv2.INTER_LINEAR)
        np.save(os.path.join(out_dir, f"resized_{w}x{h}.npy"), out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
