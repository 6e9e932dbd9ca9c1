"""Put's success and its last stages, on hand-made states: what counts as put, and what the
funnel says about the releases that do not."""

from __future__ import annotations

from types import SimpleNamespace

import torch

from maniskill_hybrid.tasks.put import PutTask
from maniskill_hybrid.tasks.step_state import StepState

GOAL = torch.tensor([0.5, 0.0, 0.04])  # the target's centre when it rests upright in the region


def _task(n: int) -> PutTask:
    """The rules alone: no scene, only what success and the stages read."""
    task = PutTask.__new__(PutTask)
    task.goal_pos = GOAL.repeat(n, 1)
    task.suction = SimpleNamespace(
        released=torch.ones(n, dtype=torch.bool), attached=torch.zeros(n, dtype=torch.bool)
    )
    return task


def _released(positions: list[list[float]], speeds: list[float]) -> StepState:
    n = len(positions)
    obj = torch.zeros(n, 7)
    obj[:, :3] = torch.tensor(positions)
    obj[:, 3] = 1.0
    tip = obj.clone()
    tip[:, 2] += 0.3  # the arm has moved away
    return StepState(
        tip=tip,
        axis=torch.tensor([0.0, 0.0, -1.0]).repeat(n, 1),
        obj=obj,
        obj_vel=torch.tensor([[s, 0.0, 0.0] for s in speeds]),
        up=torch.tensor([0.0, 0.0, 1.0]).repeat(n, 1),
        target=torch.zeros(n, dtype=torch.long),
        is_grasped=torch.zeros(n, dtype=torch.bool),
        tip_to_surface=torch.zeros(n, 3),
        tip_to_object_dist=torch.full((n,), 0.3),
        object_to_goal_dist=torch.linalg.norm(obj[:, :3] - GOAL, dim=-1),
        initial_obj_pos=torch.zeros(n, 3),
    )


def test_only_a_still_upright_target_in_the_region_is_put() -> None:
    x, y, z = GOAL.tolist()
    cases = {  # name: (position, speed) -> (released_in_region, still_in_region, success)
        "upright at rest": ([x + 0.02, y, z], 0.0, (True, True, True)),
        "tipped over": ([x + 0.02, y, z - 0.025], 0.0, (True, True, False)),
        "propped up": ([x, y, z + 0.03], 0.0, (True, True, False)),
        "still sliding": ([x, y, z], 0.2, (True, False, False)),
        "at rest outside": ([x + 0.06, y, z], 0.0, (False, False, False)),
    }
    state = _released([c[0] for c in cases.values()], [c[1] for c in cases.values()])
    task = _task(len(cases))
    stages = task._stages(state)
    got = torch.stack(
        [stages["released_in_region"], stages["still_in_region"], task._success(state)], dim=1
    )
    for row, (name, (_, _, want)) in zip(got.tolist(), cases.items(), strict=True):
        assert tuple(row) == want, name


def test_a_target_still_held_is_not_put() -> None:
    x, y, z = GOAL.tolist()
    state = _released([[x, y, z]], [0.0])
    task = _task(1)
    task.suction.attached[:] = True
    assert not bool(task._stages(state)["still_in_region"][0])
    assert not bool(task._success(state)[0])
