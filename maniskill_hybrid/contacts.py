"""Which contacts happened this step: arm vs table/floor, arm vs itself, arm vs objects.

On the CPU one pass over PhysX's contact list classifies every touching pair by entity name
(names, not ``id()``: SAPIEN hands out fresh Python wrappers). Under GPU simulation a single
batched pair-impulse query over all the pairs that matter gives the same flags.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

TOUCH_SEPARATION = 1e-4
"""m: PhysX reports pairs within the contact offset; closer than this counts as touching."""
GPU_IMPULSE_THRESHOLD = 1e-6


@dataclass
class ContactFlags:
    """Per-env booleans [N] for one control step."""

    arm_table: torch.Tensor
    """A robot link other than the base and the suction cup touches the table or the floor."""
    cup_table: torch.Tensor
    """The suction cup touches the table or the floor (penalised, not a failure: pressing the
    cup onto the table beside a flat object is part of picking it)."""
    self_collision: torch.Tensor
    """Two links of the robot touch (parent-child pairs never collide in PhysX)."""
    arm_object: torch.Tensor
    """The arm touches an object it does not hold, other than the cup touching the target."""


class ContactMonitor:
    def __init__(self, env, robot, base_link_names, cup_link_names, obstacles, pool):
        self.env, self.pool = env, pool
        self.device = env.device
        links = robot.get_links()
        self.link_names = [link.name for link in links]
        self.base_names = set(base_link_names)
        self.cup_names = set(cup_link_names)
        self.obstacle_names = set()
        for actor in obstacles:
            self.obstacle_names.update(obj.name for obj in actor._objs)
        # Pool entity name -> pool index (CPU: one env).
        self.object_index = {}
        for k, actor in enumerate(pool.actors):
            for obj in actor._objs:
                self.object_index[obj.name] = k
        self._link_set = set(self.link_names)
        self._links, self._obstacles = links, obstacles
        self._gpu_query = None

    def read(
        self, held: torch.Tensor, target: torch.Tensor, stale: torch.Tensor | None = None
    ) -> ContactFlags:
        """Contact flags of the last control step; envs marked ``stale`` (reset since) read False."""
        flags = (
            self._read_gpu(held, target)
            if self.env.gpu_sim_enabled
            else self._read_cpu(int(held[0]), int(target[0]))
        )
        if stale is not None:
            fresh = ~stale.to(self.device)
            flags = ContactFlags(
                flags.arm_table & fresh,
                flags.cup_table & fresh,
                flags.self_collision & fresh,
                flags.arm_object & fresh,
            )
        return flags

    # -- CPU ------------------------------------------------------------------------------------
    def _read_cpu(self, held: int, target: int) -> ContactFlags:
        arm_table = cup_table = self_collision = arm_object = False
        link_names = self._link_set
        for contact in self.env.scene.px.get_contacts():
            # Names first: most pairs (objects resting on the table, part by part) involve no
            # robot link, and the name test is cheaper than reading the contact points.
            body_a, body_b = contact.bodies
            a, b = body_a.entity.name, body_b.entity.name
            a_link, b_link = a in link_names, b in link_names
            if not (a_link or b_link):
                continue
            if not any(p.separation < TOUCH_SEPARATION for p in contact.points):
                continue
            if a_link and b_link:
                self_collision = True
                continue
            link, other = (a, b) if a_link else (b, a)
            if other in self.obstacle_names:
                if link in self.cup_names:
                    cup_table = True
                elif link not in self.base_names:
                    arm_table = True
                continue
            k = self.object_index.get(other)
            if k is None or k == held:
                continue
            if k == target and link in self.cup_names:
                continue
            arm_object = True
        flags = torch.tensor(
            [[arm_table], [cup_table], [self_collision], [arm_object]], device=self.device
        )
        return ContactFlags(flags[0], flags[1], flags[2], flags[3])

    # -- GPU ------------------------------------------------------------------------------------
    def _build_gpu_query(self) -> None:
        """One query over (link, obstacle), (link, link) and (link, pool object) pairs."""
        n = self.env.num_envs
        pairs, kinds = [], []
        names = self.link_names
        for li, link in enumerate(self._links):
            for obstacle in self._obstacles:
                if names[li] in self.base_names:
                    continue
                pairs.append((link, obstacle))
                kinds.append(("table", li, -1))
            for lj in range(li + 1, len(self._links)):
                pairs.append((link, self._links[lj]))
                kinds.append(("self", li, lj))
            for k, actor in enumerate(self.pool.actors):
                pairs.append((link, actor))
                kinds.append(("object", li, k))
        body_pairs = []
        for a, b in pairs:
            bodies_a = a._bodies if len(a._bodies) == n else a._bodies * n
            bodies_b = b._bodies if len(b._bodies) == n else b._bodies * n
            body_pairs += list(zip(bodies_a, bodies_b))
        self._gpu_query = self.env.scene.px.gpu_create_contact_pair_impulse_query(body_pairs)
        self._gpu_kinds = kinds

    def _read_gpu(self, held: torch.Tensor, target: torch.Tensor) -> ContactFlags:
        if self._gpu_query is None:
            self._build_gpu_query()
        px = self.env.scene.px
        px.gpu_query_contact_pair_impulses(self._gpu_query)
        n = self.env.num_envs
        impulse = self._gpu_query.cuda_impulses.torch().clone().view(len(self._gpu_kinds), n, 3)
        touching = torch.linalg.norm(impulse, dim=-1) > GPU_IMPULSE_THRESHOLD  # [pairs, N]
        arm_table = torch.zeros(n, dtype=torch.bool, device=self.device)
        cup_table = torch.zeros_like(arm_table)
        self_collision = torch.zeros_like(arm_table)
        arm_object = torch.zeros_like(arm_table)
        for row, (kind, li, other) in enumerate(self._gpu_kinds):
            hit = touching[row]
            if kind == "table":
                if self.link_names[li] in self.cup_names:
                    cup_table |= hit
                else:
                    arm_table |= hit
            elif kind == "self":
                self_collision |= hit
            else:
                allowed = (held == other) | (
                    (target == other) & (self.link_names[li] in self.cup_names)
                )
                arm_object |= hit & ~allowed
        return ContactFlags(arm_table, cup_table, self_collision, arm_object)
