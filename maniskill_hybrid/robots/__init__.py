"""Suction arms registered with ManiSkill, and the short names the tasks accept."""

from __future__ import annotations

from .kinova import KinovaSuction
from .kuka import KukaSuction
from .panda import PandaSuction
from .suction_arm import CONTROL_MODE, SuctionArm
from .uf850 import UF850Suction
from .ur5e import UR5eSuction

ROBOTS: dict[str, type[SuctionArm]] = {
    "uf850": UF850Suction,
    "kuka": KukaSuction,
    "panda": PandaSuction,
    "kinova": KinovaSuction,
    "ur5e": UR5eSuction,
}
"""Short name -> agent class. Each class is also registered under its ``<arm>_suction`` uid."""

DEFAULT_ROBOT = "uf850"


def resolve_robot(name: str) -> str:
    """Map a short name or a registered uid to the uid; unknown names raise a clear error."""
    if name in ROBOTS:
        return ROBOTS[name].uid
    uids = {cls.uid for cls in ROBOTS.values()}
    if name in uids:
        return name
    allowed = sorted(ROBOTS) + sorted(uids)
    raise ValueError(f"Unknown robot {name!r}. Supported robots: {', '.join(allowed)}")


def robot_class(name: str) -> type[SuctionArm]:
    uid = resolve_robot(name)
    return next(cls for cls in ROBOTS.values() if cls.uid == uid)


__all__ = ["CONTROL_MODE", "DEFAULT_ROBOT", "ROBOTS", "SuctionArm", "resolve_robot", "robot_class"]
