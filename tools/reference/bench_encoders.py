#!/usr/bin/python3
"""CPU timing of the reference encoders: ResNet50 (base 16 and 64, at 224 and 480) and
MinkResNet34 on ~100 000 voxels, per layer and total, median of --repeat runs.

  /usr/bin/python3 tools/reference/bench_encoders.py [--threads N] [--repeat R]
      [--voxels 100000] [--source frames:DIR] [--only resnet|mink] [--json FILE]
      [--dump-voxels COORDS.npy]

Weights are seeded random in the official layout (tools/make_random_checkpoint.py: base 16 is
the detection backbone, base 64 the occupancy one; the timing does not depend on values).
The voxels are real: the views of SOURCE (default ../shared/data/7scenes-redkitchen) are
added, every 5th, until their 1 cm voxels number at least --voxels; the first --voxels are used.
--dump-voxels writes their coordinates (int32 N x 3) for the runtime's benchmark
(bench/run_encoders.sh). The sparse run also reports its multiply-accumulates per block, counted
in one untimed pass over the same voxels (the kernel maps' pairs times Cin times Cout).
"""
import argparse
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from epref.checkpoint import Params  # noqa: E402
from epref.minkresnet import minkresnet_forward  # noqa: E402
from epref.pipeline import depth_points  # noqa: E402
from epref.sources import open_source  # noqa: E402
from epref.sparse import SparseTensor, voxelize  # noqa: E402
import make_random_checkpoint as mrc  # noqa: E402
import model_defs as md  # noqa: E402

RESNET_KIND = {16: "detection", 64: "occupancy"}   # official ResNet50 base widths


def official_weights(kind: str, prefix: str) -> Params:
    """Seeded random weights of one part (keys starting with prefix) of an official network."""
    return Params(mrc.random_state_dict(kind, md.variant_hyper(kind, "official"), 0, prefixes=(prefix,)))


class LayerTimer:
    """Hook that records the time since the previous hook (or start) per layer name."""

    def __init__(self):
        self.times = {}
        self.last = None

    def start(self):
        self.last = time.perf_counter()

    def __call__(self, name, _value):
        now = time.perf_counter()
        self.times.setdefault(name, []).append((now - self.last) * 1e3)
        self.last = now


def timed(fn, repeat):
    """(per-layer median ms, total median ms) of fn(hook) over repeat runs after one warm-up."""
    fn(lambda n, v: None)
    timer, totals = LayerTimer(), []
    for _ in range(repeat):
        timer.start()
        t0 = timer.last
        fn(timer)
        totals.append((time.perf_counter() - t0) * 1e3)
    return {k: statistics.median(v) for k, v in timer.times.items()}, statistics.median(totals)


def bench_resnet(base, size, repeat):
    from epref.resnet2d import resnet_forward
    p = official_weights(RESNET_KIND[base], "backbone.")
    x = torch.randn(1, 3, size, size, generator=torch.Generator().manual_seed(0))
    return timed(lambda hook: resnet_forward(x, p, hook=hook), repeat)


def real_voxels(source, count):
    scene = open_source(source)
    pts = []
    for v in scene.views[::5]:
        pts.append(depth_points(scene, v))
        x = voxelize(torch.from_numpy(np.concatenate(pts)), 0.01)
        if len(x) >= count:
            break
    return SparseTensor(x.coords[:count], x.feats[:count], 1)


def count_macs(fn):
    """{hook name: multiply-accumulates since the previous hook} of one pass of fn(hook)."""
    from epref import sparse_ops
    counted, macs, total = sparse_ops.gemm, {}, [0]

    def gemm(a, w):
        total[0] += int(a.shape[0]) * int(a.shape[1]) * int(w.shape[-1])
        return counted(a, w)

    def hook(name, _value):
        macs[name] = total[0]
        total[0] = 0

    sparse_ops.gemm = gemm
    try:
        fn(hook)
    finally:
        sparse_ops.gemm = counted
    return macs


def bench_mink(x, repeat):
    p = official_weights("detection", "backbone_3d.")
    macs = count_macs(lambda hook: minkresnet_forward(x, p, hook=hook))
    layers, total = timed(lambda hook: minkresnet_forward(x, p, hook=hook), repeat)
    return layers, total, macs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--voxels", type=int, default=100000)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    ap.add_argument("--source", default="frames:" + os.path.join(root, "..", "shared", "data",
                                                                  "7scenes-redkitchen"))
    ap.add_argument("--only", choices=("resnet", "mink"))
    ap.add_argument("--json", help="also write the results as JSON")
    ap.add_argument("--dump-voxels", help="write the voxel coordinates used (int32 N x 3 .npy)")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    results = {"threads": args.threads, "repeat": args.repeat, "runs": []}
    with torch.no_grad():
        if args.only != "mink":
            for base in (16, 64):
                for size in (224, 480):
                    layers, total = bench_resnet(base, size, args.repeat)
                    name = f"resnet50 base {base} at {size}x{size}"
                    results["runs"].append({"name": name, "total_ms": total, "layers_ms": layers})
        if args.only != "resnet":
            x = real_voxels(args.source, args.voxels)
            if args.dump_voxels:
                np.save(args.dump_voxels, x.coords.numpy().astype(np.int32))
            layers, total, macs = bench_mink(x, args.repeat)
            name = f"minkresnet34 (64..512) on {len(x)} voxels"
            results["runs"].append({"name": name, "total_ms": total, "layers_ms": layers,
                                    "macs": macs, "total_macs": sum(macs.values())})
    for run in results["runs"]:
        print(f"{run['name']}: {run['total_ms']:.1f} ms total ({args.threads} thread(s))")
        for k, v in run["layers_ms"].items():
            print(f"  {k:12s} {v:9.2f} ms")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
