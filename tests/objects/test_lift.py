"""The scripted expert lifts objects of the library by suction; pool resets stay fast.

The default suite lifts a fixed sample (both splits, flat, curved and concave objects);
``pytest -m slow tests/objects`` lifts every object.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from maniskill_hybrid.expert import ScriptedExpert, run_episode
from maniskill_hybrid.objects.catalog import full_catalog
from maniskill_hybrid.tasks.base import FAIL_REASONS

from .conftest import make

SAMPLE = (
    "box_1",
    "bottle_0",
    "mug_1",
    "duck_0",
    "l_beam_2",
    "teddy_0",
    "torus_1",
    "star_0",
    "spool_2",
)
SEEDS = (1, 2)


def lift_env(monkeypatch, specs):
    """HybridPick-v1 whose pool is exactly ``specs``, and a way to make pool slot k the target."""
    import maniskill_hybrid.tasks.core as task_core

    specs = list(specs)
    split = specs[0].split
    monkeypatch.setattr(task_core, "load_catalog", lambda _split: specs)
    env = make("HybridPick-v1", object_split=split, num_distractors=0, pool_size=len(specs))
    monkeypatch.undo()
    pool = env.unwrapped.pool

    def target(name: str) -> None:
        k = next(k for k in range(pool.pool_size) if pool.spec_of(0, k).name == name)

        def deal(env_idx, rng):
            pool.chosen[env_idx] = k
            return pool.chosen[env_idx]

        pool.deal = deal

    return env, target


def lift_all(monkeypatch, specs) -> dict[str, list[dict]]:
    """Per split (the pool holds one split), every object, every seed: the episode results."""
    results = {}
    for split in ("train", "unseen"):
        members = [s for s in specs if s.split == split]
        if not members:
            continue
        env, target = lift_env(monkeypatch, members)
        expert = ScriptedExpert(env)
        for spec in members:
            target(spec.name)
            results[spec.name] = [run_episode(env, expert, seed=seed) for seed in SEEDS]
        env.close()
    return results


def check(results):
    """Every seed of every object succeeds; a failure lists each seed's fail reason."""
    failed = {
        name: [FAIL_REASONS[r["fail_reason"]] if not r["success"] else "ok" for r in runs]
        for name, runs in results.items()
        if not all(r["success"] for r in runs)
    }
    assert not failed, failed


def test_expert_lifts_sampled_objects(monkeypatch):
    by_name = {s.name: s for s in full_catalog()}
    check(lift_all(monkeypatch, [by_name[n] for n in SAMPLE]))


@pytest.mark.slow
def test_expert_lifts_every_object(monkeypatch):
    check(lift_all(monkeypatch, full_catalog()))


def test_pool_reset_never_reconfigures():
    # Reset time is a benchmark figure (benchmarks/env_throughput.py), not a timed test.
    env = make("HybridPut-v1", num_distractors=3)
    base = env.unwrapped
    env.reset(seed=0)
    scene = base.scene
    for seed in range(1, 31):
        _, info = env.reset(seed=seed)
        assert not info["reconfigure"]
        env.step({"joint_vel": np.zeros(6, np.float32), "suction": 0})
    assert base.scene is scene  # same scene: objects re-dealt, not rebuilt
    targets = {int(base.pool.chosen[0, 0])}
    for seed in range(5):
        env.reset(seed=100 + seed)
        targets.add(int(base.pool.chosen[0, 0]))
    assert len(targets) > 1
    env.close()


def test_parked_objects_stay_parked():
    env = make("HybridPick-v1", num_distractors=2, pool_size=6)
    base = env.unwrapped
    env.reset(seed=3)
    for _ in range(5):
        env.step({"joint_vel": np.zeros(6, np.float32), "suction": 0})
    chosen = set(base.pool.chosen[0].tolist())
    for k in range(base.pool.pool_size):
        p = base.pool.raw_pose_of(torch.tensor([k]))[0, :3]
        on_table = bool(p[2] > -0.05)
        assert on_table == (k in chosen), (k, p)
    env.close()
