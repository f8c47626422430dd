"""Official checkpoints: the state_dict under 'state_dict', official key names, no folding."""
from typing import Dict, Iterable

import torch


class CheckpointError(KeyError):
    pass


class Params:
    """Read access to a state_dict that remembers which keys were used."""

    def __init__(self, state_dict: Dict[str, torch.Tensor]):
        self.sd = {k: (v.float() if v.is_floating_point() else v) for k, v in state_dict.items()}
        self.used = set()

    def __getitem__(self, key: str) -> torch.Tensor:
        if key not in self.sd:
            raise CheckpointError(f"checkpoint has no tensor '{key}'")
        self.used.add(key)
        return self.sd[key]

    def has(self, key: str) -> bool:
        return key in self.sd

    def keys(self, prefix: str) -> Iterable[str]:
        return [k for k in self.sd if k.startswith(prefix)]

    def bn(self, prefix: str) -> dict:
        out = {n: self[f"{prefix}.{n}"] for n in ("weight", "bias", "running_mean", "running_var")}
        if self.has(prefix + ".num_batches_tracked"):
            self.used.add(prefix + ".num_batches_tracked")
        return out

    def unused(self, prefixes=("backbone.", "backbone_3d.", "bbox_head.")):
        return sorted(k for k in self.sd if k.startswith(prefixes) and k not in self.used)


def load_checkpoint(path: str):
    """(state_dict, class names or None) of an mmengine checkpoint or a bare state_dict."""
    obj = torch.load(path, map_location="cpu")
    names = None
    if isinstance(obj, dict) and "state_dict" in obj:
        try:
            names = [str(n) for n in obj["meta"]["dataset_meta"]["classes"]]
        except (KeyError, TypeError):
            names = None
        obj = obj["state_dict"]
    if not isinstance(obj, dict) or not all(isinstance(v, torch.Tensor) for v in obj.values()):
        raise CheckpointError(f"{path}: not a state_dict of tensors")
    return obj, names


def detection_dims(p: Params) -> dict:
    """Widths, depths and class count of a detection checkpoint, read from tensor shapes."""
    def count(prefix):
        blocks = {int(k[len(prefix):].split(".")[0]) for k in p.keys(prefix)}
        return max(blocks) + 1 if blocks else 0

    dims = {
        "resnet_stem": p.sd["backbone.conv1.weight"].shape[0],
        "resnet_blocks": [count(f"backbone.layer{s}.") for s in range(1, 5)],
        "resnet_out": [p.sd[f"backbone.layer{s}.0.conv3.weight"].shape[0] for s in range(1, 5)],
        "mink_stem": p.sd["backbone_3d.conv1.kernel"].shape[2],
        "mink_blocks": [count(f"backbone_3d.layer{s}.") for s in range(1, 5)],
        "mink_out": [p.sd[f"backbone_3d.layer{s}.0.conv1.kernel"].shape[2] for s in range(1, 5)],
        "head_out": p.sd["bbox_head.conv_cls.kernel"].shape[0],
        "num_classes": p.sd["bbox_head.conv_cls.kernel"].shape[1],
        "num_reg": p.sd["bbox_head.conv_reg.kernel"].shape[1],
    }
    return dims
