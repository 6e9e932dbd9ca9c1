"""Domain randomization covers the whole split: every category is a target, seeds differ.

The default pool holds every object of the split; each reset draws the target's category
uniformly, so a few hundred episodes see them all, and the sequence is a function of the seed.
"""

from __future__ import annotations

import gymnasium as gym
import pytest

import maniskill_hybrid  # noqa: F401
from maniskill_hybrid.objects.catalog import load_catalog

CPU = dict(obs_mode="state", sim_backend="physx_cpu", render_backend="cpu")


@pytest.fixture(scope="module")
def train_env():
    env = gym.make("HybridPick-v1", **CPU)
    yield env
    env.close()


def targets(env, seed: int, resets: int) -> list[tuple[str, str]]:
    """(category, object name) of the target over one seeded reset and ``resets - 1`` more."""
    base = env.unwrapped
    out = []
    for r in range(resets):
        env.reset(seed=seed if r == 0 else None)
        slot = int(base.pool.chosen[0, 0])
        out.append((base.target_categories()[0], base.pool.spec_of(0, slot).name))
    return out


def test_default_pool_is_the_whole_split(train_env):
    pool = train_env.unwrapped.pool
    specs = load_catalog("train")
    assert pool.pool_size == len(specs)
    assert sorted(pool.spec_of(0, k).name for k in range(pool.pool_size)) == sorted(
        s.name for s in specs
    )


def test_every_category_is_a_target_within_500_resets(train_env):
    seen = targets(train_env, seed=0, resets=500)
    categories = {s.category for s in load_catalog("train")}
    counts = {c: sum(1 for cat, _ in seen if cat == c) for c in categories}
    assert set(counts) == categories and min(counts.values()) > 0, counts
    # Categories equally likely: 500 / 26 = 19 each on average; none far off.
    assert max(counts.values()) < 45, counts
    assert len({name for _, name in seen}) > 60  # most of the 81 objects, not a fixed few


def test_the_seed_decides_the_object_sequence(train_env):
    a = targets(train_env, seed=11, resets=20)
    b = targets(train_env, seed=12, resets=20)
    assert a != b
    assert targets(train_env, seed=11, resets=20) == a


def test_unseen_split_evaluation_covers_all_categories():
    env = gym.make("HybridPick-v1", object_split="unseen", **CPU)
    try:
        # The evaluation CLI's protocol: one seeded reset, then 99 more.
        seen = {cat for cat, _ in targets(env, seed=1_000_000, resets=100)}
        assert seen == {s.category for s in load_catalog("unseen")}
        assert len(seen) == 10
    finally:
        env.close()


def test_target_category_is_in_info_and_readable(train_env):
    _, info = train_env.reset(seed=3)
    base = train_env.unwrapped
    cats = base.target_categories()
    assert isinstance(cats, list) and len(cats) == base.num_envs and isinstance(cats[0], str)
    assert base.category_names[int(info["target_category"][0])] == cats[0]


def test_small_pool_is_category_balanced():
    env = gym.make("HybridPick-v1", pool_size=8, **CPU)
    try:
        pool = env.unwrapped.pool
        cats = [pool.spec_of(0, k).category for k in range(8)]
        assert len(set(cats)) == 8  # 26 categories: eight different ones
        env.reset(seed=0)
    finally:
        env.close()


@pytest.mark.parametrize("bad", [0, 82, 2.5, True])
def test_pool_size_out_of_range_is_refused(bad):
    with pytest.raises(ValueError, match="pool_size"):
        gym.make("HybridPick-v1", pool_size=bad, **CPU)
