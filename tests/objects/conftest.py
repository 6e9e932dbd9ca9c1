"""Fixtures of the object-library tests: the committed manifest, envs on physx_cpu."""

from __future__ import annotations

import json

import gymnasium as gym
import pytest

import maniskill_hybrid  # noqa: F401  (registers tasks)
from maniskill_hybrid.objects.catalog import MANIFEST, ObjectSpec, full_catalog

CPU = dict(obs_mode="state", sim_backend="physx_cpu", render_backend="cpu")


def make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, **{**CPU, **kwargs})


@pytest.fixture(scope="session")
def manifest() -> dict:
    return json.loads(MANIFEST.read_text())


@pytest.fixture(scope="session")
def specs() -> tuple[ObjectSpec, ...]:
    return full_catalog()
