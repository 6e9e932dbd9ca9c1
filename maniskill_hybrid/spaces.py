"""The hybrid action space of the tasks and conversions from every accepted action form.

The tasks speak two forms:

- ``Dict({"joint_vel": Box(-1, 1, (dof,)), "suction": Discrete(2)})``: the hybrid form that
  hybrid agents use (gymnasium's ``Dict`` sorts keys: ``joint_vel`` comes first).
- a flat ``Box(-1, 1, (dof + 1,))`` whose last element is the suction command (> 0 means ON),
  as ManiSkill does for grippers, so that ManiSkill's tools (trajectory recording, replay,
  flatten wrappers, stock baselines) work unchanged.

``step`` accepts both; ``action_space_format`` picks which one the env advertises.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

ACTION_FORMATS = ("dict", "box")
JOINT_KEY, SUCTION_KEY = "joint_vel", "suction"


def hybrid_space(dof: int) -> spaces.Dict:
    return spaces.Dict({
        JOINT_KEY: spaces.Box(-1.0, 1.0, (dof,), dtype=np.float32),
        SUCTION_KEY: spaces.Discrete(2),
    })


def flat_space(dof: int) -> spaces.Box:
    return spaces.Box(-1.0, 1.0, (dof + 1,), dtype=np.float32)


def action_spaces(dof: int, num_envs: int, fmt: str) -> tuple[spaces.Space, spaces.Space]:
    """(single, batched) action spaces; with one env ManiSkill's batched space is the single one."""
    if fmt not in ACTION_FORMATS:
        raise ValueError(f"Unknown action_space_format {fmt!r}; allowed: {ACTION_FORMATS}")
    single = hybrid_space(dof) if fmt == "dict" else flat_space(dof)
    return single, (single if num_envs == 1 else batch_space(single, num_envs))


@dataclass
class ParsedAction:
    joint_vel: torch.Tensor
    """[N, dof] float in [-1, 1] (clipped)."""
    suction_on: torch.Tensor
    """[N] bool."""
    suction_command: torch.Tensor
    """[N] float: 0/1 for the hybrid form, the raw value for the flat form."""


def _as_tensor(x, device, name: str) -> torch.Tensor:
    if isinstance(x, torch.Tensor):
        return x.to(device)
    try:
        return torch.as_tensor(np.asarray(x), device=device)
    except (TypeError, ValueError) as err:
        raise ValueError(f"Action part {name!r} is not numeric: {x!r}") from err


def parse_action(action, dof: int, num_envs: int, device) -> ParsedAction:
    """Validate and convert an action in either form; malformed actions raise ValueError."""
    if isinstance(action, dict):
        keys = set(action.keys())
        if keys != {JOINT_KEY, SUCTION_KEY}:
            raise ValueError(
                f"Hybrid action must have exactly the keys {{'{JOINT_KEY}', '{SUCTION_KEY}'}}, got {sorted(keys)}"
            )
        joint = _as_tensor(action[JOINT_KEY], device, JOINT_KEY).float()
        suction = _as_tensor(action[SUCTION_KEY], device, SUCTION_KEY)
        if joint.shape == (dof,) and num_envs == 1:
            joint = joint[None]
        if joint.shape != (num_envs, dof):
            raise ValueError(
                f"Action '{JOINT_KEY}' has shape {tuple(joint.shape)}; expected ({num_envs}, {dof})"
                + (f" or ({dof},)" if num_envs == 1 else "")
            )
        if suction.dim() == 0 or suction.shape == (num_envs, 1):
            suction = suction.reshape(-1)
        if suction.shape != (num_envs,):
            raise ValueError(f"Action '{SUCTION_KEY}' has shape {tuple(suction.shape)}; expected ({num_envs},)")
        suction_f = suction.float()
        if torch.isnan(suction_f).any() or not torch.all((suction_f == 0) | (suction_f == 1)):
            raise ValueError(f"Action '{SUCTION_KEY}' must be 0 (off) or 1 (on), got {suction.tolist()}")
        _check_finite(joint, JOINT_KEY)
        return ParsedAction(joint.clamp(-1, 1), suction_f > 0.5, suction_f)
    if isinstance(action, (np.ndarray, torch.Tensor, list, tuple)):
        flat = _as_tensor(action, device, "action").float()
        if flat.shape == (dof + 1,) and num_envs == 1:
            flat = flat[None]
        if flat.shape != (num_envs, dof + 1):
            raise ValueError(
                f"Flat action has shape {tuple(flat.shape)}; expected ({num_envs}, {dof + 1}) "
                f"({dof} joint velocities + 1 suction command), or a dict with keys "
                f"'{JOINT_KEY}' and '{SUCTION_KEY}'"
            )
        _check_finite(flat, "action")
        command = flat[:, -1]
        return ParsedAction(flat[:, :-1].clamp(-1, 1), command > 0, command.clamp(-1, 1))
    raise ValueError(
        f"Unsupported action type {type(action).__name__}; pass a dict with '{JOINT_KEY}' and "
        f"'{SUCTION_KEY}' or a flat array of {dof + 1} values"
    )


def _check_finite(x: torch.Tensor, name: str) -> None:
    if not torch.isfinite(x).all():
        raise ValueError(f"Action '{name}' contains NaN or inf: {x.tolist()}")


def to_flat(action, dof: int, num_envs: int, device) -> torch.Tensor:
    """Any accepted action as the flat form [N, dof + 1], suction as -1 (off) / +1 (on)."""
    parsed = parse_action(action, dof, num_envs, device)
    suction = torch.where(parsed.suction_on, 1.0, -1.0)[:, None]
    return torch.cat([parsed.joint_vel, suction], dim=1)
