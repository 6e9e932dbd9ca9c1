"""What ``evaluate()`` measured this step, handed to the observation through ``info``.

ManiSkill calls ``evaluate()`` and then builds the observation from its ``info``; the task's
geometry (tip and object poses, the nearest surface point, distances) is measured once, held
in a :class:`StepState`, written into ``info`` under ``state_*`` keys (plain tensors, so every
vector wrapper passes them on), and read back by the observation. Nothing hides in the env.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch

PREFIX = "state_"


@dataclass
class StepState:
    """Per-env tensors, batched over the first dimension."""

    tip: torch.Tensor
    """[N, 7] suction tip pose (position, wxyz)."""
    axis: torch.Tensor
    """[N, 3] the cup's axis (tip frame z) in the world."""
    obj: torch.Tensor
    """[N, 7] target object pose."""
    obj_vel: torch.Tensor
    """[N, 3] target object linear velocity."""
    up: torch.Tensor
    """[N, 3] the target's up axis (object frame z) in the world."""
    target: torch.Tensor
    """[N] pool slot of the target."""
    is_grasped: torch.Tensor
    """[N] the target is held by the cup."""
    tip_to_surface: torch.Tensor
    """[N, 3] from the tip to the nearest sampled surface point of the target."""
    tip_to_object_dist: torch.Tensor
    """[N] length of ``tip_to_surface``."""
    object_to_goal_dist: torch.Tensor
    """[N] from the target's centre to the goal."""
    initial_obj_pos: torch.Tensor
    """[N, 3] where the target started this episode."""

    def to_info(self) -> dict[str, torch.Tensor]:
        return {PREFIX + f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_info(cls, info: dict) -> StepState:
        return cls(**{f.name: info[PREFIX + f.name] for f in fields(cls)})
