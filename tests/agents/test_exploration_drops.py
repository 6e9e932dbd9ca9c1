"""benchmarks/exploration_drops.py: with runs of one step the share of dropped carries is the
closed form 1 - (1 - eps / 2)^steps, no epsilon drops nothing, longer runs drop fewer (a held
"on" run blocks new draws), an epsilon outside [0, 1] is refused by value, and in the
simulator one "off" step mid-carry loses the target."""

import pytest

from .helpers import load_benchmark


def test_drop_share_matches_the_closed_form_and_orders() -> None:
    drops = load_benchmark("exploration_drops")
    for eps, steps in ((0.1, 30), (0.4, 5)):
        expected = 1.0 - (1.0 - eps / 2) ** steps
        assert drops.drop_share(eps, steps, hold=1, envs=20_000, seed=0) == pytest.approx(
            expected, abs=0.015
        )
    assert drops.drop_share(0.0, 30, hold=10, envs=1000, seed=0) == 0.0
    held = drops.drop_share(0.1, 30, hold=10, envs=20_000, seed=0)
    assert held < drops.drop_share(0.1, 30, hold=1, envs=20_000, seed=0) - 0.05
    # A head that keeps "off" at 1% draws it on its own: 1 - 0.99^30 with no epsilon.
    alone = drops.drop_share(0.0, 30, hold=10, envs=20_000, seed=0, min_probability=0.01)
    assert alone == pytest.approx(1.0 - 0.99**30, abs=0.015)


def test_an_epsilon_outside_the_unit_range_is_refused() -> None:
    drops = load_benchmark("exploration_drops")
    with pytest.raises(SystemExit, match=r"\[2.0\]"):
        drops.main(drops.Args(epsilons=[0.1, 2.0]))


def test_one_off_step_mid_carry_drops_the_target() -> None:
    """The suction holds nothing through an "off": the expert's carried target is lost after
    one step without it, so each exploratory "off" in a carry is a drop, not a blip."""
    held, lost = load_benchmark("exploration_drops").held_after_off(episodes=2, off_steps=1)
    assert lost >= 1 and held == 0
