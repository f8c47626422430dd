"""Cross-check of the C++ host post-processing (ep_postprocess_tool) against the numpy oracle
in postprocess_oracle.py, on random candidates.

usage: check_postprocess.py --tool PATH
Decode is compared within float32 rounding; NMS is run by both on the same boxes and must give
the same kept rows, labels and scores, bit for bit. Exits 77 when numpy is missing.
"""
import argparse
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
except ImportError:
    sys.exit(77)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import postprocess_oracle as oracle  # noqa: E402

F32 = np.float32


def random_candidates(rng, n):
    """Anchors on the 1 cm lattice, face distances as the head makes them, random 6D inputs,
    with degenerate rows (zero y, x parallel to y, zero x) and pure yaws mixed in. (Nearly
    parallel x and y are left out: z is then rounding noise, different in every implementation.)"""
    anchors = rng.integers(-300, 500, (n, 3)).astype(F32) * F32(0.01)
    raw = rng.normal(0, 1, (n, 12)).astype(F32)
    d = np.maximum(np.exp(F32(1.3) * raw[:, :6]), F32(1e-3)).astype(F32)
    r6 = raw[:, 6:].copy()
    r6[0::17, 3:] = 0
    r6[1::17, 0:2] = 0                              # x_raw parallel to y_raw, exactly
    r6[1::17, 3:5] = 0
    r6[1::17, 2] = r6[1::17, 5] * F32(2.5)
    r6[2::17, :3] = 0
    r6[3::7, 2] = 0
    r6[3::7, 5] = 0
    return anchors, np.concatenate([d, r6], axis=1).astype(F32)


def clustered_scene(rng, n, classes):
    """Boxes around objects, as a detector proposes them, with exact score ties, scores at the
    threshold, duplicated boxes and a NaN row."""
    objects = np.c_[rng.uniform(0, 6, (n // 15 + 1, 2)), rng.uniform(0.2, 1.8, (n // 15 + 1, 2)),
                    rng.uniform(-3.2, 3.2, n // 15 + 1)]
    o = objects[rng.integers(0, len(objects), n)]
    boxes = np.zeros((n, 9), dtype=F32)
    boxes[:, 0:2] = o[:, 0:2] + rng.uniform(-0.2, 0.2, (n, 2))
    boxes[:, 2] = rng.uniform(0, 2, n)
    boxes[:, 3:5] = o[:, 2:4] * rng.uniform(0.7, 1.3, (n, 2))
    boxes[:, 5] = rng.uniform(0.2, 2, n)
    boxes[:, 6] = o[:, 4] + rng.uniform(-0.4, 0.4, n)
    boxes[:, 7:9] = rng.uniform(-0.3, 0.3, (n, 2))
    boxes[5::40] = boxes[4::40][: len(boxes[5::40])]
    boxes[7, 0] = np.nan
    scores = np.round(rng.uniform(0, 0.2, (n, classes)) * 256) / 256
    scores[rng.uniform(size=(n, classes)) < 0.3] = 0
    scores[::13, 0] = 0.01
    return boxes, scores.astype(F32)


def save(path, array):
    np.save(path, np.ascontiguousarray(array))
    return path


def run_tool(tool, *args):
    subprocess.run([tool, *args], check=True)


def tool_nms(tool, tmp, boxes, scores, *options):
    out = tempfile.mkdtemp(dir=tmp)
    run_tool(tool, "nms", save(os.path.join(out, "in_boxes.npy"), boxes),
             save(os.path.join(out, "in_scores.npy"), scores), out, *options)
    load = lambda name: np.load(os.path.join(out, name + ".npy"))  # noqa: E731
    return load("candidates"), load("labels"), load("scores"), load("boxes"), load("summary")


def compare_nms(name, tool, tmp, boxes, scores, expected, max_boxes=None, keep_pitch_roll=False,
                pair_slots=None):
    """expected: oracle.nms(boxes, scores), computed once per scene."""
    options = []
    if max_boxes is not None:
        options += ["--max", str(max_boxes)]
    if keep_pitch_roll:
        options += ["--keep-pitch-roll"]
    if pair_slots is not None:
        options += ["--pair-slots", str(pair_slots)]
    idx, lab, sc, out_boxes, summary = tool_nms(tool, tmp, boxes, scores, *options)
    want_idx, want_lab, want_sc = expected
    total = len(want_idx)
    if max_boxes is not None:
        want_idx, want_lab, want_sc = oracle.limit(want_idx, want_lab, want_sc, max_boxes)
    problems = []
    if not (np.array_equal(idx, want_idx) and np.array_equal(lab, want_lab)):
        problems.append(f"kept rows differ: {len(idx)} vs {len(want_idx)} boxes, first difference at "
                        f"{int(np.argmax(np.r_[idx[:len(want_idx)] != want_idx[:len(idx)], True]))}")
    elif not np.array_equal(sc.view(np.uint32), want_sc.view(np.uint32)):
        problems.append("scores differ")
    else:
        want_boxes = boxes[want_idx].copy()
        if not keep_pitch_roll:
            want_boxes[:, 7:9] = 0
        if not np.array_equal(out_boxes.view(np.uint32), want_boxes.view(np.uint32)):
            problems.append("boxes differ")
    if summary[1] != total - len(want_idx):
        problems.append(f"dropped {summary[1]}, expected {total - len(want_idx)}")
    if pair_slots is not None and not summary[4]:
        problems.append("the per-class fallback did not run")
    print(f"nms {name}: {len(idx)} boxes kept of {len(boxes)} candidates x {scores.shape[1]} classes, "
          f"{summary[3]} overlapping pairs, {summary[1]} dropped: {'ok' if not problems else problems}")
    return not problems


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tool", required=True)
    args = ap.parse_args()
    rng = np.random.default_rng(20240605)
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        anchors, pred = random_candidates(rng, 600)
        run_tool(args.tool, "decode", save(os.path.join(tmp, "anchors.npy"), anchors),
                 save(os.path.join(tmp, "pred.npy"), pred), os.path.join(tmp, "boxes.npy"))
        got = np.load(os.path.join(tmp, "boxes.npy"))
        want = oracle.decode(anchors, pred)
        err = np.abs(got.astype(np.float64) - want)
        angle = np.abs((got[:, 6:].astype(np.float64) - want[:, 6:] + np.pi) % (2 * np.pi) - np.pi)
        err[:, 6:] = angle
        # A centre is anchor + R s: its rounding scales with the anchor and the box size.
        scale = np.maximum(np.abs(want).astype(np.float64), 1.0)
        scale[:, :3] = np.maximum(scale[:, :3], np.abs(want[:, 3:6]).max(axis=1, keepdims=True))
        worst = float((err / scale).max())
        decode_ok = np.isfinite(got).all() and worst <= 4e-6
        print(f"decode: {len(got)} candidates, worst error {worst:.2e} relative to the scale of each value: "
              f"{'ok' if decode_ok else 'FAILED'}")
        ok &= bool(decode_ok)

        boxes, scores = want[:300], rng.uniform(0, 0.03, (300, 3)).astype(F32)
        ok &= compare_nms("decoded", args.tool, tmp, boxes, scores, oracle.nms(boxes, scores))
        boxes, scores = clustered_scene(rng, 300, 4)
        expected = oracle.nms(boxes, scores)
        ok &= compare_nms("clustered", args.tool, tmp, boxes, scores, expected)
        ok &= compare_nms("clustered, pitch and roll kept", args.tool, tmp, boxes, scores, expected,
                          keep_pitch_roll=True)
        ok &= compare_nms("clustered, at most 100 boxes", args.tool, tmp, boxes, scores, expected,
                          max_boxes=100)
        ok &= compare_nms("clustered, 20 pair slots", args.tool, tmp, boxes, scores, expected, pair_slots=20)
    print("ok" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
