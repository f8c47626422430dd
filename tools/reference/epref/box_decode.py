"""Head outputs -> scored 9-DoF boxes: 6D rotation (y primary) -> ZXY Euler, min-corner anchor."""
import torch


def _normalize(v: torch.Tensor) -> torch.Tensor:
    return v / (torch.norm(v, dim=1, keepdim=True) + 1e-8)


def ortho6d_to_matrix(x_raw: torch.Tensor, y_raw: torch.Tensor) -> torch.Tensor:
    """[N, 3, 3] with columns (x, y, z): y = y_raw/|y_raw|, z = x_raw x y normalised, x = y x z."""
    y = _normalize(y_raw)
    z = _normalize(torch.cross(x_raw, y, dim=1))
    x = torch.cross(y, z, dim=1)
    return torch.stack([x, y, z], dim=2)


def matrix_to_euler_zxy(m: torch.Tensor) -> torch.Tensor:
    """Intrinsic ZXY Tait-Bryan angles (alpha about z, beta about x, gamma about y)."""
    alpha = torch.atan2(-m[:, 0, 1], m[:, 1, 1])
    beta = torch.asin(m[:, 2, 1])
    gamma = torch.atan2(-m[:, 2, 0], m[:, 2, 2])
    return torch.stack([alpha, beta, gamma], dim=1)


def _axis_rotation(axis: str, angle: torch.Tensor) -> torch.Tensor:
    c, s = torch.cos(angle), torch.sin(angle)
    one, zero = torch.ones_like(angle), torch.zeros_like(angle)
    if axis == "X":
        flat = (one, zero, zero, zero, c, -s, zero, s, c)
    elif axis == "Y":
        flat = (c, zero, s, zero, one, zero, -s, zero, c)
    else:
        flat = (c, -s, zero, s, c, zero, zero, zero, one)
    return torch.stack(flat, dim=-1).reshape(angle.shape + (3, 3))


def euler_zxy_to_matrix(euler: torch.Tensor) -> torch.Tensor:
    """R = R_z(alpha) @ R_x(beta) @ R_y(gamma), active right-handed rotations."""
    rz = _axis_rotation("Z", euler[:, 0])
    rx = _axis_rotation("X", euler[:, 1])
    ry = _axis_rotation("Y", euler[:, 2])
    return torch.matmul(torch.matmul(rz, rx), ry)


def decode_boxes(points: torch.Tensor, bbox_pred: torch.Tensor) -> torch.Tensor:
    """points [N, 3] anchors (metres), bbox_pred [N, 12] -> [N, 9] (centre, size, alpha beta gamma)."""
    if len(bbox_pred) == 0:
        return bbox_pred.new_zeros((0, 9))
    d = bbox_pred
    shift = torch.stack(((d[:, 1] - d[:, 0]) / 2, (d[:, 3] - d[:, 2]) / 2,
                         (d[:, 5] - d[:, 4]) / 2), dim=-1).view(-1, 1, 3)
    euler = matrix_to_euler_zxy(ortho6d_to_matrix(d[:, 6:9], d[:, 9:12]))
    rot_t = euler_zxy_to_matrix(euler).transpose(-2, -1)
    center = points + torch.bmm(shift, rot_t)[:, 0, :]
    size = torch.stack((d[:, 0] + d[:, 1], d[:, 2] + d[:, 3], d[:, 4] + d[:, 5]), dim=-1)
    return torch.cat((center, size, euler), dim=-1)
