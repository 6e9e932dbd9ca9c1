"""HybridMove-v1: take the target by suction and carry it to a goal on the table."""

from __future__ import annotations

import numpy as np
import torch
from mani_skill.utils.registration import register_env

from .base import HybridTaskEnv
from .core import GoalMarker, TaskCore
from .expert_plan import ExpertPlan
from .step_state import StepState


class MoveTask(TaskCore):
    """The rules of HybridMove-v1, whatever simulates it (see ``HybridMoveEnv``)."""

    goal_threshold = 0.03
    expert_plan = ExpertPlan()
    goal_marker = GoalMarker("sphere", goal_threshold)

    def _sample_goal(
        self, rng: np.random.RandomState, target_xy: np.ndarray, target_half: np.ndarray
    ) -> np.ndarray:
        return self._sample_table_goal(rng, target_xy, target_half)

    def _success(self, state: StepState) -> torch.Tensor:
        return self._held_at_goal(state, self.goal_threshold)


@register_env("HybridMove-v1", max_episode_steps=100)
class HybridMoveEnv(MoveTask, HybridTaskEnv):
    """
    **Task Description:**
    Take the target object by suction and carry it, held, to a goal on the table (green
    sphere at the height the target rests at).

    **Randomizations:**
    - objects, poses, masses and friction as in HybridReach-v1
    - the goal: in the spawn region, at least ``goal_clearance`` (0.12 m) from the target

    **Success Conditions:**
    - the target is held and its centre is within ``goal_threshold`` (0.03 m) of the goal,
      so it is carried low over the table, not lifted high

    **Fail Conditions:**
    - as in HybridReach-v1
    """
