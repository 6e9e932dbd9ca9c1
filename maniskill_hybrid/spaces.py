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
    return spaces.Dict(
        {
            JOINT_KEY: spaces.Box(-1.0, 1.0, (dof,), dtype=np.float32),
            SUCTION_KEY: spaces.Discrete(2),
        }
    )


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


def _as_array(x, name: str):
    """A numpy array, or a torch tensor if it lives on a GPU.

    Validation runs on numpy for CPU data: on tiny arrays a numpy call costs ~1 us against
    ~4 us for torch, and this runs every control step.
    """
    if isinstance(x, torch.Tensor):
        return x.detach().numpy() if x.device.type == "cpu" else x.detach()
    try:
        return np.asarray(x)
    except (TypeError, ValueError) as err:
        raise ValueError(f"Action part {name!r} is not numeric: {x!r}") from err


def _numeric(x, name: str):
    if isinstance(x, np.ndarray) and not (np.issubdtype(x.dtype, np.number) or x.dtype == np.bool_):
        raise ValueError(f"Action part {name!r} is not numeric: {x!r}")
    return x


def _finite(x) -> bool:
    return (
        bool(torch.isfinite(x).all()) if isinstance(x, torch.Tensor) else bool(np.isfinite(x).all())
    )


def _tensor(x, device) -> torch.Tensor:
    if isinstance(x, torch.Tensor):
        return x.to(device=device, dtype=torch.float32)
    return torch.as_tensor(x, dtype=torch.float32, device=device)


def parse_action(action, dof: int, num_envs: int, device) -> ParsedAction:
    """Validate and convert an action in either form; malformed actions raise ValueError."""
    if isinstance(action, dict):
        keys = set(action.keys())
        if keys != {JOINT_KEY, SUCTION_KEY}:
            raise ValueError(
                f"Hybrid action must have exactly the keys {{'{JOINT_KEY}', '{SUCTION_KEY}'}}, got {sorted(keys)}"
            )
        joint = _numeric(_as_array(action[JOINT_KEY], JOINT_KEY), JOINT_KEY)
        suction = _numeric(_as_array(action[SUCTION_KEY], SUCTION_KEY), SUCTION_KEY)
        if tuple(joint.shape) == (dof,) and num_envs == 1:
            joint = joint.reshape(1, dof)
        if tuple(joint.shape) != (num_envs, dof):
            raise ValueError(
                f"Action '{JOINT_KEY}' has shape {tuple(joint.shape)}; expected ({num_envs}, {dof})"
                + (f" or ({dof},)" if num_envs == 1 else "")
            )
        if suction.ndim == 0 or tuple(suction.shape) == (num_envs, 1):
            suction = suction.reshape(-1)
        if tuple(suction.shape) != (num_envs,):
            raise ValueError(
                f"Action '{SUCTION_KEY}' has shape {tuple(suction.shape)}; expected ({num_envs},)"
            )
        if not bool(((suction == 0) | (suction == 1)).all()):
            raise ValueError(
                f"Action '{SUCTION_KEY}' must be 0 (off) or 1 (on), got {suction.tolist()}"
            )
        if not _finite(joint):
            raise ValueError(f"Action '{JOINT_KEY}' contains NaN or inf: {joint.tolist()}")
        suction_f = _tensor(suction, device)
        return ParsedAction(_tensor(joint, device).clamp(-1, 1), suction_f > 0.5, suction_f)
    if isinstance(action, (np.ndarray, torch.Tensor, list, tuple)):
        flat = _numeric(_as_array(action, "action"), "action")
        if tuple(flat.shape) == (dof + 1,) and num_envs == 1:
            flat = flat.reshape(1, dof + 1)
        if tuple(flat.shape) != (num_envs, dof + 1):
            raise ValueError(
                f"Flat action has shape {tuple(flat.shape)}; expected ({num_envs}, {dof + 1}) "
                f"({dof} joint velocities + 1 suction command), or a dict with keys "
                f"'{JOINT_KEY}' and '{SUCTION_KEY}'"
            )
        if not _finite(flat):
            raise ValueError(f"Action 'action' contains NaN or inf: {flat.tolist()}")
        flat = _tensor(flat, device)
        command = flat[:, -1]
        return ParsedAction(flat[:, :-1].clamp(-1, 1), command > 0, command.clamp(-1, 1))
    raise ValueError(
        f"Unsupported action type {type(action).__name__}; pass a dict with '{JOINT_KEY}' and "
        f"'{SUCTION_KEY}' or a flat array of {dof + 1} values"
    )


def to_flat(action, dof: int, num_envs: int, device) -> torch.Tensor:
    """Any accepted action as the flat form [N, dof + 1], suction as -1 (off) / +1 (on)."""
    parsed = parse_action(action, dof, num_envs, device)
    suction = torch.where(parsed.suction_on, 1.0, -1.0)[:, None]
    return torch.cat([parsed.joint_vel, suction], dim=1)
