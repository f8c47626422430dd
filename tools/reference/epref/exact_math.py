"""Small float64 helpers with a fixed operation order.

The C++ runtime reproduces point unprojection and axis alignment bit-exactly, so these avoid
BLAS (whose summation order and FMA use are unspecified): every sum is left to right, every
product a single IEEE multiply.
"""
import numpy as np


def matmul4(a, b):
    """4x4 float64 product, out[i][j] = ((a[i0]b[0j] + a[i1]b[1j]) + a[i2]b[2j]) + a[i3]b[3j]."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    out = np.zeros((4, 4), dtype=np.float64)
    for i in range(4):
        for j in range(4):
            s = a[i, 0] * b[0, j]
            s = s + a[i, 1] * b[1, j]
            s = s + a[i, 2] * b[2, j]
            s = s + a[i, 3] * b[3, j]
            out[i, j] = s
    return out


def transform_points(m, x, y, z):
    """Rows 0..2 of m (4x4 float64) applied to column arrays x, y, z (float64), fixed order."""
    ox = ((m[0, 0] * x + m[0, 1] * y) + m[0, 2] * z) + m[0, 3]
    oy = ((m[1, 0] * x + m[1, 1] * y) + m[1, 2] * z) + m[1, 3]
    oz = ((m[2, 0] * x + m[2, 1] * y) + m[2, 2] * z) + m[2, 3]
    return ox, oy, oz
