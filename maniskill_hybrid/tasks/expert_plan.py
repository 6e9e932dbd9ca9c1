"""How the scripted expert solves a task: the waypoint plan a task file declares.

Every plan starts the same way (above the target's grasp point, then down onto it); the task
says whether to attach at all, how to carry, and whether to let go at the goal. The expert
(``maniskill_hybrid.expert``) reads only this, never the task's class.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class ExpertPlan:
    attach: bool = True
    """Turn suction on at the grasp point (False: only touch it, as Reach asks)."""
    carry: Literal["direct", "over_then_lower"] = "over_then_lower"
    """"direct": after lifting, go straight to the goal (Pick's goal is in the air);
    "over_then_lower": move over the goal at carrying height, then lower onto it."""
    release_at_goal: bool = False
    """Lower the target onto the table at the goal and turn suction off (Put)."""
