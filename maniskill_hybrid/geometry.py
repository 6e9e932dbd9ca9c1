"""Batched quaternion helpers (wxyz, as SAPIEN and ManiSkill store them)."""

from __future__ import annotations

import torch

# q (x) p = L(q) p and p (x) q = R(q) p; rotating v is q (x) v (x) q* = L(q) R(q)^T v. Building
# L and R by one gather each keeps this to a handful of torch calls, which is what costs time
# for the small batches of CPU simulation (~10 us against ~75 us for the 30-op textbook form).
_L_INDEX = torch.tensor([0, 1, 2, 3, 1, 0, 3, 2, 2, 3, 0, 1, 3, 2, 1, 0])
_L_SIGN = torch.tensor([1, -1, -1, -1, 1, 1, -1, 1, 1, 1, 1, -1, 1, -1, 1, 1], dtype=torch.float32)
_R_SIGN = torch.tensor([1, -1, -1, -1, 1, 1, 1, -1, 1, -1, 1, 1, 1, 1, -1, 1], dtype=torch.float32)
_CACHE: dict = {}


def _constants(device: torch.device, dtype: torch.dtype):
    key = (device, dtype)
    if key not in _CACHE:
        _CACHE[key] = (_L_INDEX.to(device), _L_SIGN.to(device, dtype), _R_SIGN.to(device, dtype))
    return _CACHE[key]


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """[..., 3, 3] rotation matrices of unit quaternions [..., 4]."""
    index, l_sign, r_sign = _constants(q.device, q.dtype)
    gathered = q[..., index]
    shape = (*q.shape[:-1], 4, 4)
    left = (gathered * l_sign).reshape(shape)
    right = (gathered * r_sign).reshape(shape)
    return (left @ right.transpose(-1, -2))[..., 1:, 1:]


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors v [N, 3] by quaternions q [N, 4] (a matrix product: cross is slow on CPU)."""
    return (quat_to_matrix(q) @ v[..., None])[..., 0]


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        dim=-1,
    )


def quat_conj(q: torch.Tensor) -> torch.Tensor:
    return torch.cat([q[..., :1], -q[..., 1:]], dim=-1)


def quat_from_yaw(yaw: torch.Tensor) -> torch.Tensor:
    """Quaternions of rotations by ``yaw`` about +z."""
    half = yaw / 2
    zeros = torch.zeros_like(half)
    return torch.stack([torch.cos(half), zeros, zeros, torch.sin(half)], dim=-1)
