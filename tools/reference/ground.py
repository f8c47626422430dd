#!/usr/bin/python3
"""PyTorch reference of the EmbodiedScan grounder: a source and prompts in, one 9-DoF box per prompt out.

  /usr/bin/python3 tools/reference/ground.py --checkpoint X.pth --vocab DIR \
      --source manifest:PATH|frames:DIR --prompt "find the chair ..." [--prompt ...] \
      [--mode multiview|continuous] [--window N] [--dump DIR] [--out FILE.jsonl|-] \
      [--every K] [--max-frames N] [--top-k K] [--threads N]
"""
import argparse
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "text"))

import torch  # noqa: E402

import bpe_tokenizer  # noqa: E402
from epref.checkpoint import CheckpointError, load_checkpoint  # noqa: E402
from epref.grounding import Grounder, GrounderConfig  # noqa: E402
from epref.pipeline import run_source  # noqa: E402
from epref.sources import open_source  # noqa: E402


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def _box(b):
    return {"center": [_num(v) for v in b[0:3]], "size": [_num(v) for v in b[3:6]],
            "euler_zxy": [_num(v) for v in b[6:9]]}


def prompt_record(r, top_k: int) -> dict:
    """One prompt's answer, the keys of `embodied run --task ground`."""
    if r.error is not None or r.order is None or len(r.order) == 0:
        return {"prompt": r.prompt, "tokens": r.tokens, "box": None, "score": None, "topk": [],
                "truncated": r.truncated, **({"error": r.error} if r.error else {})}
    best = r.order[0]
    out = {"prompt": r.prompt, "tokens": r.tokens, "box": _box(r.boxes[best]), "score": _num(r.scores[best]),
           "topk": [dict(_box(r.boxes[i]), score=_num(r.scores[i])) for i in r.order[1:top_k]],
           "truncated": r.truncated}
    return out


def tokenize(prompts, vocab_dir):
    """(text, ids, truncated, error) per prompt; invalid UTF-8 is an error for that prompt only."""
    tok = bpe_tokenizer.load(vocab_dir) if vocab_dir else None
    out = []
    for p in prompts:
        raw = p.encode("utf-8", "surrogateescape")
        shown = raw.decode("utf-8", "replace")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            out.append((shown, [], False, f"prompt is not valid UTF-8 (byte {e.start})"))
            continue
        if tok is None:
            raise ValueError("--vocab DIR is needed to tokenize prompts")
        ids, truncated = tok.encode(text)
        out.append((text, ids, truncated, None))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", required=True, help="official .pth (weights under state_dict)")
    ap.add_argument("--vocab", help="RoBERTa tokenizer folder (vocab.json, merges.txt)")
    ap.add_argument("--source", required=True, help="manifest:PATH or frames:DIR")
    ap.add_argument("--prompt", action="append", default=[], help="a prompt (repeatable)")
    ap.add_argument("--mode", choices=("multiview", "continuous"), default="multiview")
    ap.add_argument("--window", type=int, help="continuous: fuse only the last N views (default: all)")
    ap.add_argument("--dump", help="write every intermediate tensor under DIR (docs/dump-names.md)")
    ap.add_argument("--out", help="JSON lines, one per answer ('-' = stdout)")
    ap.add_argument("--max-frames", type=int, help="use at most N views (after --every)")
    ap.add_argument("--every", type=int, default=1, help="use every K-th view")
    ap.add_argument("--top-k", type=int, default=10, help="boxes per prompt: the answer and the next K-1")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (1 = deterministic)")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    try:
        if not args.prompt:
            raise ValueError("give at least one --prompt")
        prompts = tokenize(args.prompt, args.vocab)
        scene = open_source(args.source).select(args.every, args.max_frames)
        if not scene.views:
            raise ValueError("no views selected")
        state_dict, _ = load_checkpoint(args.checkpoint)
        grounder = Grounder(state_dict, GrounderConfig(mode=args.mode, top_k=args.top_k))
        grounder.prompts = prompts
    except (OSError, ValueError, KeyError, CheckpointError) as e:
        print(f"ground: {e}", file=sys.stderr)
        return 2
    out = None
    if args.out == "-":
        out = sys.stdout
    elif args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        out = open(args.out, "w", encoding="utf-8")
    try:
        with torch.no_grad():
            for answer in run_source(scene, grounder, args.dump, log, window=args.window):
                g = answer.det
                if out:
                    rec = {"frame": answer.frame, "timestamp": answer.timestamp,
                           "grounding": [prompt_record(r, args.top_k) for r in g.prompts],
                           "latency_ms": {k: round(float(v), 3) for k, v in g.latency_ms.items()},
                           "prompt_latency_ms": [{k: round(float(v), 3) for k, v in r.latency_ms.items()}
                                                 for r in g.prompts],
                           "num_points": answer.num_points, "visual_tokens": g.tokens}
                    out.write(json.dumps(rec) + "\n")
                    out.flush()
    except (OSError, ValueError) as e:
        print(f"ground: {e}", file=sys.stderr)
        return 1
    finally:
        if out and out is not sys.stdout:
            out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
