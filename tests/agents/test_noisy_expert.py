"""The noisy expert's contact counts split an episode at its first attach."""

from __future__ import annotations

import numpy as np
import pytest

from .helpers import load_benchmark

noisy = load_benchmark("noisy_expert")


def info(attached: bool = False, **contacts: bool) -> dict:
    flags = {kind: np.array([contacts.get(kind, False)]) for kind in noisy.CONTACT_KINDS}
    return {"stage_attached": np.array([attached]), **flags}


def test_contacts_count_per_phase_and_episode() -> None:
    counts = noisy.ContactSteps()
    for _ in range(2):
        counts.episode()
        counts.step(info(cup_table_contact=True))
        counts.step(info(cup_table_contact=True))
        counts.step(info(attached=True, self_collision=True))
        counts.step(info())  # attached stays true after the first attach
    assert counts.steps["before attach"] == 4 and counts.steps["after attach"] == 4
    assert counts.steps[("before attach", "cup_table_contact")] == 4
    assert counts.episodes[("before attach", "cup_table_contact")] == 2
    assert counts.steps[("after attach", "self_collision")] == 2
    assert counts.steps[("after attach", "cup_table_contact")] == 0
    before, after = counts.lines()
    assert "cup_table_contact 4 (in 2 episodes)" in before
    assert "self_collision 2 (in 2 episodes)" in after


def test_env_kwargs_must_be_a_json_object() -> None:
    with pytest.raises(ValueError, match="--env-kwargs must be a JSON object"):
        noisy.main(noisy.Args(env_kwargs="[1]"))
