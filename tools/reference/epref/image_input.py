"""Colour image -> the network's normalised 480x480 RGB input (official test pipeline)."""
import cv2
import numpy as np
import torch

INPUT_SIZE = 480                                   # Resize(scale=(480, 480), keep_ratio=False)
MEAN_RGB = (123.675, 116.28, 103.53)
STD_RGB = (58.395, 57.12, 57.375)


def read_bgr(path: str) -> np.ndarray:
    img = cv2.imread(path, cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"{path}: cannot read the colour image")
    return img


def preprocess(bgr: np.ndarray):
    """uint8 BGR H x W x 3 -> (float32 [3, 480, 480] RGB, float32 (w_scale, h_scale)).

    cv2 INTER_LINEAR resize on the 8-bit BGR pixels, BGR -> RGB, float, (x - mean) / std.
    """
    h, w = bgr.shape[:2]
    resized = cv2.resize(bgr, (INPUT_SIZE, INPUT_SIZE), interpolation=cv2.INTER_LINEAR)
    rgb = torch.from_numpy(np.ascontiguousarray(resized[:, :, ::-1].transpose(2, 0, 1)))
    x = rgb.float()
    mean = torch.tensor(MEAN_RGB, dtype=torch.float32).view(3, 1, 1)
    std = torch.tensor(STD_RGB, dtype=torch.float32).view(3, 1, 1)
    scale = torch.tensor([INPUT_SIZE / w, INPUT_SIZE / h], dtype=torch.float32)
    return (x - mean) / std, scale
