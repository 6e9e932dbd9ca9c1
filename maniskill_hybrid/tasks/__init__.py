"""The four hybrid tasks; importing this module registers them with ManiSkill/gymnasium."""

from .base import FAIL_REASONS, HybridTaskEnv
from .move import HybridMoveEnv
from .pick import HybridPickEnv
from .put import HybridPutEnv
from .reach import HybridReachEnv

TASK_IDS = ("HybridReach-v1", "HybridPick-v1", "HybridMove-v1", "HybridPut-v1")

__all__ = [
    "FAIL_REASONS",
    "TASK_IDS",
    "HybridTaskEnv",
    "HybridReachEnv",
    "HybridPickEnv",
    "HybridMoveEnv",
    "HybridPutEnv",
]
