#!/usr/bin/env python3
"""Seeds for fuzz_model_file: small but complete model files of every kind.

  fuzz_model_file.seeds.py OUT_DIR

Widths of 1 to 4 channels keep each file to a few kilobytes, so the fuzzer starts from inputs
that pass every check, definition included.
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
import model_defs as md  # noqa: E402
import model_file as mf  # noqa: E402

SMALL = {
    "detection": {"image.stem_channels": 1, "image.stage_planes": [1, 1, 1, 1], "image.stage_blocks": [1, 1, 1, 1],
                  "sparse.stem_channels": 1, "sparse.stage_channels": [1, 1, 1, 1],
                  "sparse.stage_blocks": [1, 1, 1, 1], "head.in_channels": [5, 5, 5, 5], "head.out_channels": 1},
    "occupancy": {"image.stem_channels": 1, "image.stage_planes": [1, 1, 1, 1], "image.stage_blocks": [1, 1, 1, 1],
                  "fpn.out_channels": 1, "sparse.stem_channels": 1, "sparse.stage_channels": [1, 1, 1, 1],
                  "sparse.stage_blocks": [1, 1, 1, 1], "neck.in_channels": 2, "neck.out_channels": 1},
    "grounding": {"image.stem_channels": 1, "image.stage_planes": [1, 1, 1, 1], "image.stage_blocks": [1, 1, 1, 1],
                  "sparse.stem_channels": 1, "sparse.stage_channels": [1, 1, 1, 1],
                  "sparse.stage_blocks": [1, 1, 1, 1], "neck.in_channels": [5, 5, 5, 5], "neck.out_channels": 1,
                  "text.vocab_size": 4, "text.max_position_embeddings": 4, "text.hidden_size": 2,
                  "text.num_layers": 1, "text.intermediate_size": 2, "text.num_heads": 1,
                  "decoder.num_layers": 1, "decoder.embed_dims": 2, "decoder.ffn_channels": 2,
                  "decoder.num_heads": 1, "head.num_reg_outs": 9},
}


def main() -> int:
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(0)
    for kind, widths in SMALL.items():
        defn = md.load_definition(kind)
        h = md.variant_hyper(kind, "tiny")
        h.update(widths)
        classes = defn["class_names"][:3] if kind != "grounding" else []
        if kind != "grounding":
            h["num_classes"] = len(classes)
        tensors = [(n, rng.standard_normal(s).astype(np.float32)) for n, s in md.file_tensors(md.layout(kind, h))]
        blobs = {"vocab.json": b'{"a": 0}', "merges.txt": b"#version: 0.2\n"} if kind == "grounding" else {}
        for dtype in ("fp32", "fp16"):
            mf.write_model_file(os.path.join(out, f"{kind}-{dtype}.epm"), kind, "seed", h, classes, blobs, tensors,
                                dtype, alignment=64)
    return 0


if __name__ == "__main__":
    sys.exit(main())
