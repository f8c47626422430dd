#!/usr/bin/env python3
"""Writes the .npy files tests/io/test_npy.cpp reads: arrays numpy itself saved, in every dtype
the reader accepts, the three format versions, odd shapes, and files it must refuse.

    write_numpy_files.py OUT_DIR

Values follow simple rules the test recomputes (element i of a float array is i / 4 - 1, ...).
"""
import os
import sys

import numpy as np


def save(path, array, version=None):
    with open(path, "wb") as f:
        np.lib.format.write_array(f, array, version=version, allow_pickle=False)


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)

    def p(name):
        return os.path.join(out, name)

    # Accepted: every dtype, shapes of 0 to 3 dimensions, versions 1.0, 2.0 and 3.0.
    np.save(p("f4_2x3.npy"), (np.arange(6, dtype="<f4") / 4 - 1).reshape(2, 3))
    np.save(p("f8_4x3.npy"), (np.arange(12, dtype="<f8") * 0.125).reshape(4, 3))
    np.save(p("i4_5.npy"), np.arange(-2, 3, dtype="<i4"))
    np.save(p("i8_2x2.npy"), np.array([[1 << 40, -3], [0, 7]], dtype="<i8"))
    np.save(p("u1_3x4x2.npy"), np.arange(24, dtype="u1").reshape(3, 4, 2))
    np.save(p("u2_3.npy"), np.array([0, 1, 65535], dtype="<u2"))
    np.save(p("f4_scalar.npy"), np.array(2.5, dtype="<f4"))
    np.save(p("f4_0x3.npy"), np.zeros((0, 3), dtype="<f4"))
    save(p("f4_v2.npy"), (np.arange(6, dtype="<f4") / 4 - 1).reshape(2, 3), version=(2, 0))
    save(p("f4_v3.npy"), (np.arange(6, dtype="<f4") / 4 - 1).reshape(2, 3), version=(3, 0))
    # A C-contiguous copy of a transposed array is C order: accepted.
    np.save(p("f4_transposed.npy"), np.ascontiguousarray((np.arange(6, dtype="<f4") / 4 - 1).reshape(3, 2).T))

    # Refused: big-endian, Fortran order, other dtypes, a structured dtype, a cut file.
    np.save(p("f4_big_endian.npy"), np.arange(6, dtype=">f4").reshape(2, 3))
    np.save(p("f4_fortran.npy"), np.asfortranarray((np.arange(6, dtype="<f4") / 4 - 1).reshape(2, 3)))
    np.save(p("f2.npy"), np.arange(4, dtype="<f2"))
    np.save(p("bool.npy"), np.array([True, False]))
    np.save(p("structured.npy"), np.zeros(3, dtype=[("x", "<f4"), ("y", "<i4")]))
    np.save(p("f4_cut.npy"), np.arange(100, dtype="<f4"))
    with open(p("f4_cut.npy"), "rb") as f:
        whole = f.read()
    with open(p("f4_cut.npy"), "wb") as f:
        f.write(whole[:-4])
    print(f"numpy {np.__version__}: wrote {len(os.listdir(out))} files to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
