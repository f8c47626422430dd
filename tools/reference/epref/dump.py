"""Writes intermediate tensors as .npy files under the names of docs/dump-names.md."""
import os
import time
from typing import Optional

import numpy as np
import torch


class Dumper:
    """Saves arrays under a folder; coordinates become int32, features float32."""

    def __init__(self, root: Optional[str]):
        self.root = root
        self.seconds = 0.0          # time spent writing, kept out of the reported latencies
        if root:
            os.makedirs(root, exist_ok=True)

    def __bool__(self):
        return self.root is not None

    def sub(self, name: str) -> "Dumper":
        return Dumper(os.path.join(self.root, name) if self.root else None)

    def save(self, name: str, value, dtype=None):
        if not self.root:
            return
        t0 = time.perf_counter()
        if isinstance(value, torch.Tensor):
            value = value.detach().cpu().numpy()
        arr = np.asarray(value)
        if dtype is not None:
            arr = arr.astype(dtype)
        elif arr.dtype == np.float64:
            arr = arr.astype(np.float32)
        elif arr.dtype == np.int64:
            arr = arr.astype(np.int32)
        elif arr.dtype == np.bool_:
            arr = arr.astype(np.uint8)
        np.save(os.path.join(self.root, name + ".npy"), np.ascontiguousarray(arr))
        self.seconds += time.perf_counter() - t0
