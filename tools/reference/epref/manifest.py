"""Reader of the scene manifest (docs/scene-manifest.md)."""
import json
import os

import numpy as np

from .scene import Scene, View, pad44


class ManifestError(ValueError):
    pass


def _matrix(obj, key, where):
    try:
        return pad44(obj[key])
    except (ValueError, TypeError) as e:
        raise ManifestError(f"{where}: '{key}' is not a 3x3 or 4x4 matrix ({e})") from e


def read_manifest(path: str) -> Scene:
    with open(path, "r", encoding="utf-8") as f:
        doc = json.load(f)
    if doc.get("format") != "embodied-scene-manifest":
        raise ManifestError(f"{path}: 'format' must be \"embodied-scene-manifest\"")
    if doc.get("version") != 1:
        raise ManifestError(f"{path}: unsupported version {doc.get('version')!r} (expected 1)")
    if "depth_shift" not in doc:
        raise ManifestError(f"{path}: missing 'depth_shift'")
    root = os.path.dirname(os.path.abspath(path))

    def rel(p):
        return os.path.join(root, p)

    axis_align = _matrix(doc, "axis_align_matrix", path) if "axis_align_matrix" in doc else np.eye(4)
    scene_k = _matrix(doc, "cam2img", path) if "cam2img" in doc else None
    scene_kd = _matrix(doc, "depth_cam2img", path) if "depth_cam2img" in doc else None
    views = []
    last_ts = None
    for i, v in enumerate(doc.get("views", [])):
        where = f"{path}: views[{i}]"
        for key in ("image", "depth", "cam2global"):
            if key not in v:
                raise ManifestError(f"{where}: missing '{key}'")
        k = _matrix(v, "cam2img", where) if "cam2img" in v else scene_k
        if k is None:
            raise ManifestError(f"{where}: no 'cam2img' (per view or scene)")
        if "depth_cam2img" in v:
            kd = _matrix(v, "depth_cam2img", where)
        elif scene_kd is not None:
            kd = scene_kd
        else:
            kd = k
        ts = v.get("timestamp")
        if ts is not None:
            ts = float(ts)
            if last_ts is not None and ts < last_ts:
                raise ManifestError(f"{where}: timestamp {ts} goes backwards (previous {last_ts})")
            last_ts = ts
        views.append(View(image=rel(v["image"]), depth=rel(v["depth"]), cam2img=k,
                          depth_cam2img=kd, cam2global=_matrix(v, "cam2global", where),
                          timestamp=ts, points=rel(v["points"]) if "points" in v else None,
                          source_index=i))
    if not views:
        raise ManifestError(f"{path}: no views")
    return Scene(name=doc.get("name", os.path.splitext(os.path.basename(path))[0]),
                 axis_align=axis_align, depth_shift=float(doc["depth_shift"]), views=views,
                 points=rel(doc["points"]) if "points" in doc else None)
