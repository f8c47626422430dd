"""Answers as JSON lines, in the format of `embodied run ... --out` (frame, timestamp, boxes)."""
import json
import math


def _num(v):
    """A float, or None (JSON null) when it is not finite (strict JSON has no NaN/Infinity)."""
    v = float(v)
    return v if math.isfinite(v) else None


def answer_record(answer, class_names=None, keep_pitch_roll=False) -> dict:
    det = answer.det
    boxes = det.boxes_unzeroed if keep_pitch_roll else det.boxes
    out = []
    for b, label, score in zip(boxes, det.labels, det.scores):
        label = int(label)
        name = class_names[label] if class_names and label < len(class_names) else f"class_{label}"
        out.append({"center": [_num(v) for v in b[0:3]], "size": [_num(v) for v in b[3:6]],
                    "euler_zxy": [_num(v) for v in b[6:9]], "label": name, "label_id": label,
                    "score": _num(score)})
    return {"frame": answer.frame, "timestamp": answer.timestamp, "boxes": out,
            "latency_ms": {k: round(float(v), 3) for k, v in det.latency_ms.items()},
            "num_points": answer.num_points}


def write_line(f, record: dict):
    f.write(json.dumps(record) + "\n")
    f.flush()
