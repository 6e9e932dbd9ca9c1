"""maniskill_hybrid: ManiSkill3 suction-arm tasks with hybrid actions.

Importing the package registers the suction arms and the tasks ``HybridReach-v1``,
``HybridPick-v1``, ``HybridMove-v1`` and ``HybridPut-v1`` with ManiSkill and gymnasium, and
their PyBullet twins ``pybullet/Hybrid*-v1`` with gymnasium (``maniskill_hybrid.bullet``).
"""

from . import bullet, robots, tasks  # noqa: F401  (registration side effects)
from .rewards import RewardWeights
from .robots import ROBOTS, resolve_robot
from .tasks import FAIL_REASONS, TASK_IDS

bullet.register()
__version__ = "0.1.0"
__all__ = ["FAIL_REASONS", "ROBOTS", "TASK_IDS", "RewardWeights", "resolve_robot"]
