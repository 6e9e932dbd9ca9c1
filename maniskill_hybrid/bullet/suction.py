"""Suction and contacts in PyBullet, behind the interfaces the SAPIEN tasks use.

The attach rule is :class:`~maniskill_hybrid.robots.suction.SuctionCup`'s own (the same code
decides when the cup may take an object); what holds it is a fixed constraint between the tip
and the object, created at attach time and removed at release. Contacts are classified as
:class:`~maniskill_hybrid.contacts.ContactMonitor` does, from PyBullet's contact points.
"""

from __future__ import annotations

import torch

from ..contacts import TOUCH_SEPARATION, ContactFlags
from ..robots.suction import SuctionCup
from .client import pb

HOLD_FORCE = 500.0
"""N: the constraint's force limit, far above what a 0.6 kg object needs under full-speed
motion, so the hold is rigid as SAPIEN's drive is."""


class BulletSuctionCup(SuctionCup):
    """``"constraint"``: a PyBullet fixed constraint holds what the cup attached."""

    modes = ("constraint",)

    def __init__(self, env, arm, pool, mode: str = "constraint"):
        super().__init__(env, arm, pool, mode)
        self.client = pool.client

    def _create_drive(self, env_i: int, k: int) -> None:
        # Held by the cup link (0.1 kg), not the massless tip frame: a constraint between a
        # 1e-4 kg link and a 0.6 kg object converges poorly and lets it slip centimetres. The
        # frames are today's relative pose, from the cup's centre of mass (PyBullet's frame).
        c, arm, body = self.client, self.arm, self.pool.bodies[k]
        cup = pb.getLinkState(arm.body, arm.cup_link, physicsClientId=c)
        obj = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        inv_p, inv_q = pb.invertTransform(cup[0], cup[1])
        rel_p, rel_q = pb.multiplyTransforms(inv_p, inv_q, obj[0], obj[1])
        cid = pb.createConstraint(
            arm.body,
            arm.cup_link,
            body,
            -1,
            pb.JOINT_FIXED,
            [0, 0, 0],
            parentFramePosition=rel_p,
            childFramePosition=[0, 0, 0],
            parentFrameOrientation=rel_q,
            physicsClientId=c,
        )
        pb.changeConstraint(cid, maxForce=HOLD_FORCE, physicsClientId=c)
        self._set_cup_collisions(body, False)  # sealed on it: the cup no longer pushes it off
        self._drives[env_i] = (cid, body)

    def _remove_drive(self, env_i: int) -> None:
        entry = self._drives.pop(env_i, None)
        if entry is not None:
            cid, body = entry
            pb.removeConstraint(cid, physicsClientId=self.client)
            self._set_cup_collisions(body, True)

    def _set_cup_collisions(self, body: int, enable: bool) -> None:
        for link in self.arm.cup_links:
            pb.setCollisionFilterPair(
                self.arm.body, body, link, -1, int(enable), physicsClientId=self.client
            )

    def after_substep(self) -> None:
        """Nothing to do: the constraint holds the object through every substep."""


class BulletContacts:
    """Arm vs table/floor, arm vs itself, arm vs objects, from PyBullet's contact points."""

    def __init__(self, client: int, arm, obstacles: set[int], pool):
        self.client, self.arm, self.obstacles, self.pool = client, arm, obstacles, pool

    def read(self, held: torch.Tensor, target: torch.Tensor, stale=None) -> ContactFlags:
        arm_table = cup_table = self_collision = arm_object = False
        if stale is None or not bool(stale[0]):
            held_k, target_k = int(held[0]), int(target[0])
            for point in pb.getContactPoints(bodyA=self.arm.body, physicsClientId=self.client):
                if point[8] >= TOUCH_SEPARATION:
                    continue
                other, link, other_link = point[2], point[3], point[4]
                if other == self.arm.body:
                    self_collision |= link != other_link
                elif other in self.obstacles:
                    if link in self.arm.cup_links:
                        cup_table = True
                    elif link not in self.arm.base_links:
                        arm_table = True
                else:
                    k = self.pool.body_slot(other)
                    if k is None or k == held_k:
                        continue
                    if k == target_k and link in self.arm.cup_links:
                        continue
                    arm_object = True
        flag = lambda v: torch.tensor([v])  # noqa: E731
        return ContactFlags(
            flag(arm_table), flag(cup_table), flag(self_collision), flag(arm_object)
        )
