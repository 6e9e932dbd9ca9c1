"""HybridPut-v1: carry the target to a goal region, release it there, and let it rest."""

from __future__ import annotations

import numpy as np
import torch
from mani_skill.utils.registration import register_env

from .base import HybridTaskEnv
from .core import GoalMarker, TaskCore
from .expert_plan import ExpertPlan
from .step_state import StepState


class PutTask(TaskCore):
    """The rules of HybridPut-v1, whatever simulates it (see ``HybridPutEnv``)."""

    region_radius = 0.05
    goal_marker = GoalMarker("disc", region_radius)
    expert_plan = ExpertPlan(release_at_goal=True)
    rest_speed = 0.05
    rest_height_tolerance = 0.015

    def _sample_goal(
        self, rng: np.random.RandomState, target_xy: np.ndarray, target_half: np.ndarray
    ) -> np.ndarray:
        return self._sample_table_goal(rng, target_xy, target_half)

    def _in_region(self, state: StepState) -> torch.Tensor:
        return (
            torch.linalg.norm(state.obj[:, :2] - self.goal_pos[:, :2], dim=-1) < self.region_radius
        )

    def _released_in_region(self, state: StepState) -> torch.Tensor:
        return self.suction.released & ~self.suction.attached & self._in_region(state)

    def _holding_credit(self, state: StepState) -> torch.Tensor:
        # The release the task asks for keeps the credit; a drop anywhere else loses it.
        return state.is_grasped | self._released_in_region(state)

    def _still(self, state: StepState) -> torch.Tensor:
        return torch.linalg.norm(state.obj_vel, dim=-1) < self.rest_speed

    def _stages(self, state: StepState) -> dict[str, torch.Tensor]:
        # Near the goal: held above the region; then released inside it; then still inside it
        # at any height. An episode that came to rest in the region and still failed has its
        # target lying at the wrong height: tipped over (or propped on another object).
        stages = super()._stages(state)
        stages["near_goal"] = state.is_grasped & self._in_region(state)
        stages["released_in_region"] = self._released_in_region(state)
        stages["still_in_region"] = stages["released_in_region"] & self._still(state)
        return stages

    def _success(self, state: StepState) -> torch.Tensor:
        # Within the tolerance both ways: a target that tipped over lies lower than it rests
        # upright, and does not count as put.
        resting = (state.obj[:, 2] - self.goal_pos[:, 2]).abs() < self.rest_height_tolerance
        return self._released_in_region(state) & resting & self._still(state)


@register_env("HybridPut-v1", max_episode_steps=100)
class HybridPutEnv(PutTask, HybridTaskEnv):
    """
    **Task Description:**
    Take the target object by suction, carry it to the goal region (green disc on the table),
    turn suction off there, and leave it resting inside the region.

    **Randomizations:**
    - objects, poses, masses and friction as in HybridReach-v1
    - the goal region's centre: in the spawn region, at least ``goal_clearance`` (0.12 m)
      from the target

    **Success Conditions:**
    - the target has been released (it was held, suction is now off), its centre lies within
      ``region_radius`` (0.05 m) of the region's centre in xy, it rests on the table the way up
      it started (centre within 0.015 m of its resting height: one that tipped over lies lower)
      and it is still (speed < 0.05 m/s)

    **Fail Conditions:**
    - as in HybridReach-v1
    """
