"""Save and restore a task's whole state: ManiSkill's sim and controller state, the suction
cup's, and the task's own buffers (goal, dealt objects, histories, potentials).

ManiSkill's own ``set_state`` rebuilds only actors and articulations from a flat vector and
its ``set_state_dict`` leaves the PD targets as they were; both matter for replaying a
trajectory or for partial resets of GPU batches (``reset_to_env_states``).
"""

from __future__ import annotations

import torch
from mani_skill.utils.structs.pose import Pose


class TaskStateMixin:
    """Mixed into the task base before ManiSkill's ``BaseEnv``; the task lists its buffers in
    ``_task_state()``."""

    def _task_state(self) -> dict[str, torch.Tensor]:
        raise NotImplementedError

    def get_state_dict(self):
        """ManiSkill's sim and controller state plus suction and task state ([N, k] tensors)."""
        state = super().get_state_dict()
        state["suction"] = self.suction.get_state()
        state["task"] = {
            key: value.reshape(self.num_envs, -1).clone()
            for key, value in self._task_state().items()
        }
        return state

    def set_state_dict(self, state: dict, env_idx: torch.Tensor | None = None):
        state = dict(state)
        suction = state.pop("suction", None)
        task = state.pop("task", None)
        controller = state.get("controller")
        super().set_state_dict(state, env_idx)
        idx = (
            torch.arange(self.num_envs, device=self.device)
            if env_idx is None
            else torch.as_tensor(env_idx, device=self.device).long()
        )
        if controller is not None:  # ManiSkill's set_state_dict leaves the PD targets as they were
            target = torch.as_tensor(controller["target_qpos"], device=self.device).float()
            ctrl = self.agent.controller
            ctrl._target_qpos[idx] = target if target.shape[0] == len(idx) else target[idx]
            ctrl.set_drive_targets(ctrl._target_qpos)
        if task is not None:
            for key, dst in self._task_state().items():
                src = torch.as_tensor(task[key], device=self.device).to(dst.dtype)
                src = src if src.shape[0] == len(idx) else src[idx]
                dst[idx] = src.reshape(len(idx), *dst.shape[1:])
            if self.goal_site is not None:
                self.goal_site.set_pose(Pose.create_from_pq(self._marker_position(self.goal_pos)))
        if suction is not None:
            self.suction.set_state(suction, idx)

    def set_state(self, state: torch.Tensor, env_idx: torch.Tensor | None = None):
        """Restore a flat state vector: every part of ``get_state_dict``, suction and task too."""
        state = torch.as_tensor(state)
        width = state_width(self._init_raw_state)
        if state.dim() != 2 or state.shape[1] != width:
            raise ValueError(
                f"set_state expects a [N, {width}] state vector, got shape {tuple(state.shape)}"
            )
        self.set_state_dict(unflatten_like(self._init_raw_state, state), env_idx)


def state_width(template: dict) -> int:
    """Columns of the flat vector that ``flatten_state_dict`` makes of ``template``."""
    return sum(
        state_width(v) if isinstance(v, dict) else (v.shape[-1] if v.dim() > 1 else 1)
        for v in template.values()
    )


def unflatten_like(template: dict, flat: torch.Tensor, start: int = 0) -> dict:
    """Cut a flat [N, D] state back into the nested layout of ``template`` (insertion order,
    as ManiSkill's ``flatten_state_dict`` writes it)."""

    def cut(node, offset):
        out = {}
        for key, value in node.items():
            if isinstance(value, dict):
                out[key], offset = cut(value, offset)
            else:
                width = value.shape[-1] if value.dim() > 1 else 1
                out[key] = flat[:, offset : offset + width] if value.dim() > 1 else flat[:, offset]
                offset += width
        return out, offset

    return cut(template, start)[0]
