"""benchmarks/release_probe.py: every episode of a (tiny) Put run lands in exactly one class,
a let-go without success is told apart by where the target ended, the let-go state splits the
target's motion and place as stated, and an env without an attach stage is refused by name."""

import re

import numpy as np
import pytest

from hybrid_agents.training.off_policy import train

from .helpers import load_benchmark, tiny_config


def test_each_put_episode_is_counted_in_one_class(tmp_path, capsys) -> None:
    run = tmp_path / "put"
    train(tiny_config(run, env_id="HybridPut-v1", robot="uf850", max_episode_steps=8,
                      total_env_steps=120, learning_starts=60, checkpoint_interval=60))  # fmt: skip
    probe = load_benchmark("release_probe")
    probe.main(probe.Args(checkpoint=str(run), episodes=3))
    lines = capsys.readouterr().out.splitlines()
    counts = {}
    for line in lines[1 : 1 + len(probe.CLASSES)]:
        kind, rest = line.strip().split(":", 1)
        counts[kind] = int(re.match(r"\s*(\d+)", rest).group(1))
    assert set(counts) == set(probe.CLASSES) and sum(counts.values()) == 3
    assert lines[1 + len(probe.CLASSES)] == "at the let-go (medians):"


def test_a_let_go_without_success_is_classed_by_where_the_target_ended() -> None:
    classify = load_benchmark("release_probe").classify
    in_region = {"attached": True, "released_in_region": True, "still_in_region": True}
    assert classify(True, True, True, in_region, at_rest=True) == "success"
    assert classify(False, False, False, {}, at_rest=False) == "never attached"
    assert classify(False, True, False, {"attached": True}, at_rest=False) == "held to the end"
    # Still in the region at the end and no success: it lies at the wrong height.
    assert classify(False, True, True, in_region, at_rest=True) == "tipped in it"
    # Still there once (let go from a still hover) but not at the end: it fell and rolled out.
    assert classify(False, True, True, in_region, at_rest=False) == "left the region"
    assert classify(False, True, True, {"attached": True}, at_rest=False) == "let go elsewhere"


def test_let_go_state_splits_motion_and_place() -> None:
    probe = load_benchmark("release_probe")
    infos = {
        "state_obj_vel": np.array([[0.3, -0.4, -0.2]]),
        "state_obj": np.array([[0.13, 0.04, 0.1, 1, 0, 0, 0]]),
    }
    state = probe.let_go_state(infos, goal=np.array([0.1, 0.0, 0.02]))
    assert set(state) == set(probe.LET_GO)
    assert state["speed"] == pytest.approx(np.sqrt(0.29))
    assert state["horizontal"] == pytest.approx(0.5) and state["vertical"] == pytest.approx(-0.2)
    assert state["height"] == pytest.approx(0.08) and state["xy_distance"] == pytest.approx(0.05)


def test_an_env_without_an_attach_stage_is_refused(tmp_path) -> None:
    train(tiny_config(tmp_path / "toy", max_episode_steps=5))
    probe = load_benchmark("release_probe")
    with pytest.raises(SystemExit, match="stage_attached"):
        probe.main(probe.Args(checkpoint=str(tmp_path / "toy"), episodes=1))
