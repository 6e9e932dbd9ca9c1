"""maniskill_hybrid: ManiSkill3 suction-arm tasks with hybrid actions.

Importing the package registers the robots and the tasks ``HybridReach-v1``,
``HybridPick-v1``, ``HybridMove-v1`` and ``HybridPut-v1`` with ManiSkill and gymnasium.
"""

__version__ = "0.1.0"
