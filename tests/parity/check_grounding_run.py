#!/usr/bin/env python3
"""Runs `embodied run --task ground` on the fixture's views and prompts and compares each
prompt's answer with the reference's: the same ids and truncation, the same top-1 box (9
values within 1e-3) and score (within 1e-4), the next boxes' scores; and a prompt that is not
valid UTF-8 is answered with an error while the others are answered.

    check_grounding_run.py EMBODIED FIXTURE_DIR
"""
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(os.path.dirname(ROOT), "shared", "data", "7scenes-redkitchen")


def flat(box):
    return box["center"] + box["size"] + box["euler_zxy"]


def main():
    embodied, fixture = sys.argv[1], sys.argv[2]
    model = os.path.join(fixture, "tiny.epm")
    if not os.path.exists(model):
        print("no fixture: skipping")
        return 77
    with open(os.path.join(fixture, "prompts.txt"), encoding="utf-8") as f:
        prompts = [l.rstrip("\n") for l in f if l.strip()]
    out = os.path.join(fixture, "runtime_ground.jsonl")
    cmd = [os.fsencode(embodied), b"run", b"--model", os.fsencode(model), b"--task", b"ground", b"--source",
           os.fsencode("frames:" + DATA), b"--mode", b"multiview", b"--every", b"20", b"--max-frames", b"3",
           b"--out", os.fsencode(out), b"--quiet"]
    for p in prompts:
        cmd += [b"--prompt", p.encode("utf-8")]
    cmd += [b"--prompt", b"the \xff chair"]
    env = dict(os.environ, EP_VK_DEVICE=os.environ.get("EP_VK_DEVICE", "llvmpipe"))
    subprocess.run(cmd, check=True, env=env)
    ref = [json.loads(l) for l in open(os.path.join(fixture, "reference.jsonl"))]
    got = [json.loads(l) for l in open(out)]
    if len(ref) != 1 or len(got) != 1:
        print(f"answers: reference {len(ref)}, runtime {len(got)}")
        return 1
    rg, gg = ref[0]["grounding"], got[0]["grounding"]
    failures = 0
    if len(gg) != len(prompts) + 1:
        print(f"runtime answered {len(gg)} prompts, expected {len(prompts) + 1}")
        return 1
    for i, (r, g) in enumerate(zip(rg, gg)):
        dbox = max(abs(a - b) for a, b in zip(flat(r["box"]), flat(g["box"])))
        dscore = abs(r["score"] - g["score"])
        dnext = max([abs(a["score"] - b["score"]) for a, b in zip(r["topk"], g["topk"])] or [0.0])
        ok = (r["tokens"] == g["tokens"] and r["truncated"] == g["truncated"] and dbox < 1e-3 and dscore < 1e-4
              and len(g["topk"]) == len(r["topk"]) and dnext < 1e-4)
        print(f"prompt {i} ({len(g['tokens'])} ids, truncated {g['truncated']}): top-1 box max |diff| {dbox:.2e}, "
              f"score {g['score']:.6f} vs {r['score']:.6f}, next scores max |diff| {dnext:.2e} "
              f"{'ok' if ok else 'MISMATCH'}")
        failures += 0 if ok else 1
    bad = gg[-1]
    if "error" not in bad or bad["box"] is not None or bad["tokens"]:
        print(f"the invalid prompt was not refused: {bad}")
        failures += 1
    else:
        print(f"invalid prompt: {bad['error']}")
    print(f"visual tokens: reference {ref[0]['visual_tokens']}, runtime {got[0]['counters'].get('visual_tokens')}")
    if ref[0]["visual_tokens"] != got[0]["counters"].get("visual_tokens"):
        failures += 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
