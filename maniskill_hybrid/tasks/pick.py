"""HybridPick-v1: take the target by suction and lift it to a goal point above the table."""

from __future__ import annotations

import numpy as np
import torch
from mani_skill.utils.registration import register_env

from .base import HybridTaskEnv
from .core import GoalMarker, TaskCore
from .expert_plan import ExpertPlan
from .step_state import StepState


class PickTask(TaskCore):
    """The rules of HybridPick-v1, whatever simulates it (see ``HybridPickEnv``)."""

    goal_threshold = 0.03
    expert_plan = ExpertPlan(carry="direct")
    goal_marker = GoalMarker("sphere", goal_threshold)

    def _sample_goal(
        self, rng: np.random.RandomState, target_xy: np.ndarray, target_half: np.ndarray
    ) -> np.ndarray:
        center = np.asarray(self.task_cfg.spawn_center)
        extent = np.asarray(self.task_cfg.spawn_half_size)
        xy = np.clip(target_xy + rng.uniform(-0.1, 0.1, 2), center - extent, center + extent)
        z = rng.uniform(*self.task_cfg.goal_height)
        return np.array([xy[0], xy[1], z], np.float32)

    def _success(self, state: StepState) -> torch.Tensor:
        return self._held_at_goal(state, self.goal_threshold)


@register_env("HybridPick-v1", max_episode_steps=100)
class HybridPickEnv(PickTask, HybridTaskEnv):
    """
    **Task Description:**
    Turn suction on at the target object's surface, and lift it to the goal point (green
    sphere) above the table.

    **Randomizations:**
    - objects, poses, masses and friction as in HybridReach-v1
    - the goal: within 0.1 m (xy) of the target's start, ``goal_height`` (0.1-0.3 m) above
      the table

    **Success Conditions:**
    - the target is held by the suction cup and its centre is within ``goal_threshold``
      (0.03 m) of the goal

    **Fail Conditions:**
    - as in HybridReach-v1
    """
