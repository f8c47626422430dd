#!/usr/bin/env python3
"""CTest fixture: TUM RGB-D, ScanNet-export and EmbodiedScan-demo layouts written from the first
N frames of the 7-Scenes redkitchen sample, for `embodied run --source tum:/scannet:/demo:`.

    write_layouts.py SEVEN_SCENES_DIR OUT_DIR [N]

Writes OUT_DIR/{tum,scannet,demo}/. Writes nothing when the sample is absent (the runs on
the layouts then skip).
"""
import os
import shutil
import sys

import cv2
import numpy as np

K = "585 0 320 0\n0 585 240 0\n0 0 1 0\n0 0 0 1\n"
# Demo poses are of the body frame (x forward, y left, z up): R_body = R_cam * M^T.
BODY_TO_OPTICAL = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=np.float64)


def quaternion(r):
    """xyzw of a rotation matrix (nearest rotation first: 7-Scenes rotations are orthonormal to ~1e-4)."""
    u, _, vt = np.linalg.svd(r)
    r = u @ vt
    w = np.sqrt(max(0.0, 1 + np.trace(r))) / 2
    if w > 1e-6:
        return [(r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w), w]
    i = int(np.argmax(np.diag(r)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = np.sqrt(max(0.0, 1 + r[i, i] - r[j, j] - r[k, k])) * 2
    q = [0.0, 0.0, 0.0, (r[k, j] - r[j, k]) / s]
    q[i], q[j], q[k] = s / 4, (r[j, i] + r[i, j]) / s, (r[k, i] + r[i, k]) / s
    return q


def tum_line(stamp, pose, r):
    t = pose[:3, 3]
    q = quaternion(r)
    return f"{stamp} {t[0]:.9f} {t[1]:.9f} {t[2]:.9f} {q[0]:.12f} {q[1]:.12f} {q[2]:.12f} {q[3]:.12f}\n"


def main():
    src, out = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 25
    if not os.path.isdir(src):
        print(f"{src}: absent, no layouts written")
        return 0
    stems = sorted(f[: -len(".color.jpg")] for f in os.listdir(src) if f.endswith(".color.jpg"))[:n]
    tum, scannet, demo = (os.path.join(out, d) for d in ("tum", "scannet", "demo"))
    shutil.rmtree(out, ignore_errors=True)
    for d in (tum + "/rgb", tum + "/depth", demo + "/rgb", demo + "/depth"):
        os.makedirs(d)
    for d in ("color", "depth", "pose", "intrinsic"):
        os.makedirs(os.path.join(scannet, d))
    for path, text in ((tum + "/camera-intrinsics.txt", K), (scannet + "/intrinsic/intrinsic_color.txt", K),
                       (scannet + "/intrinsic/intrinsic_depth.txt", K), (demo + "/intrinsic.txt", K)):
        open(path, "w").write(text)
    rgb, depth, gt = ["# colour\n"], ["# depth\n"], ["# timestamp tx ty tz qx qy qz qw\n"]
    poses = ["timestamp x y z qx qy qz qw\n"]
    for i, stem in enumerate(stems):
        base = os.path.join(src, stem)
        mm = cv2.imread(base + ".depth.png", cv2.IMREAD_UNCHANGED)
        mm[mm == 65535] = 0  # 7-Scenes' invalid depth; the other layouts store 0
        pose = np.loadtxt(base + ".pose.txt")
        td, tc = f"{1305031102.0 + i / 30:.6f}", f"{1305031102.005 + i / 30:.6f}"
        # TUM: depth in 1/5000 m, colour 5 ms after its depth, ground truth at the colour times.
        cv2.imwrite(f"{tum}/depth/{td}.png", (mm.astype(np.uint32) * 5).clip(0, 65535).astype(np.uint16))
        shutil.copyfile(base + ".color.jpg", f"{tum}/rgb/{tc}.jpg")
        depth.append(f"{td} depth/{td}.png\n")
        rgb.append(f"{tc} rgb/{tc}.jpg\n")
        gt.append(tum_line(tc, pose, pose[:3, :3]))
        # ScanNet export: numbered files, depth in mm.
        shutil.copyfile(base + ".color.jpg", f"{scannet}/color/{i}.jpg")
        cv2.imwrite(f"{scannet}/depth/{i}.png", mm)
        shutil.copyfile(base + ".pose.txt", f"{scannet}/pose/{i}.txt")
        # Demo: body-frame poses in poses.txt (with its header line), depth in mm.
        shutil.copyfile(base + ".color.jpg", f"{demo}/rgb/{td}.jpg")
        cv2.imwrite(f"{demo}/depth/{td}.png", mm)
        poses.append(tum_line(td, pose, pose[:3, :3] @ BODY_TO_OPTICAL.T))
    for path, lines in ((tum + "/rgb.txt", rgb), (tum + "/depth.txt", depth), (tum + "/groundtruth.txt", gt),
                        (demo + "/poses.txt", poses)):
        open(path, "w").write("".join(lines))
    ident = "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
    open(scannet + "/axis_align_matrix.txt", "w").write(ident)
    open(demo + "/axis_align_matrix.txt", "w").write(ident)
    print(f"{len(stems)} frames in tum/, scannet/ and demo/ under {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
