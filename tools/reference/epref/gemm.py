"""Row-major GEMM for the sparse layers.

Debian's torch links the reference (netlib) BLAS, about 3 GFLOP/s on one core; its oneDNN
inner-product primitive (the one nn.Linear uses on mkldnn tensors) is about 10x faster. Both
are deterministic for a fixed thread count; they differ in accumulation order only (~1e-7
relative). EP_REFERENCE_GEMM=blas forces the plain matmul.
"""
import os

import torch

_USE_ONEDNN = (os.environ.get("EP_REFERENCE_GEMM", "onednn") != "blas"
               and torch.backends.mkldnn.is_available()
               and hasattr(torch._C._nn, "mkldnn_linear"))


def gemm(a: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """a [N, Cin] @ w [Cin, Cout] in float32."""
    if not _USE_ONEDNN or a.shape[0] == 0 or a.shape[1] == 0:
        return a @ w
    out = torch._C._nn.mkldnn_linear(a.contiguous().to_mkldnn(), w.t().contiguous().to_mkldnn())
    return out.to_dense()
