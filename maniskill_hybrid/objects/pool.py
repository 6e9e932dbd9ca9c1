"""A pool of objects loaded once and re-dealt at every reset.

Rebuilding a SAPIEN scene costs 0.4-0.8 s, so the task never reconfigures per episode.
Instead the pool builds ``pool_size`` objects per parallel env at load time (by default every
object of the split); each reset chooses ``num_active`` of them, the target first, its
category drawn uniformly from the categories in the pool, and the task places those on the
table while the rest are parked far from the robot, every object at the height where its
convex parts rest (``rest_height``), so nothing falls or bounces at the start of an episode.

On physx_cpu the parked objects are made kinematic: resting on the floor they would add
hundreds of contact pairs that every step has to read (a whole-split pool: 263 pairs, 0.6x the
steps/s), while kinematic bodies make none with the static floor. Under GPU simulation every
parallel env holds its own draw of objects: pool slot ``k`` is one merged :class:`Actor` whose
per-env bodies may be different objects (body types cannot be switched per env there).
"""

from __future__ import annotations

import numpy as np
import sapien
import torch
from mani_skill.utils.structs.actor import Actor
from mani_skill.utils.structs.pose import Pose

from ..geometry import quat_from_yaw, quat_to_matrix
from .catalog import SURFACE_POINTS, ObjectSpec

PARK_ORIGIN = (2.0, 2.0)
"""Where unused objects rest, on the floor, far outside every arm's reach."""
PARK_SPACING = 0.3
PARK_COLUMNS = 10


def park_xy(k: int) -> tuple[float, float]:
    """The parking spot of pool slot ``k``: a grid of ``PARK_COLUMNS`` columns (objects are at
    most 0.15 m across, so neighbours never touch)."""
    return PARK_ORIGIN[0] + PARK_SPACING * (k % PARK_COLUMNS), PARK_ORIGIN[1] + PARK_SPACING * (
        k // PARK_COLUMNS
    )


def take(per_object: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``per_object[i, index[i]]`` for every env i, for a [N, M, ...] tensor.

    A flat ``index_select`` is used because two-tensor advanced indexing of a [N, M, P, 3]
    tensor takes ~7 ms on the CPU build of torch, against ~10 us for this.
    """
    n, m = per_object.shape[:2]
    flat = per_object.reshape(n * m, *per_object.shape[2:])
    return flat.index_select(0, torch.arange(n, device=index.device) * m + index)


class ObjectPool:
    """Objects of one split, dealt per episode; all per-env data are batched tensors."""

    def __init__(
        self, env, specs: list[ObjectSpec], pool_size: int, num_active: int, floor_z: float
    ):
        if num_active > pool_size:
            raise ValueError(f"num_active ({num_active}) exceeds pool_size ({pool_size})")
        self.env = env
        self.scene = env.scene
        self.specs = specs
        self.pool_size = pool_size
        self.num_active = num_active
        self.floor_z = floor_z
        self.device = env.device
        self.actors: list[Actor] = []
        self._park_kinematic = not env.gpu_sim_enabled

    # -- load time ----------------------------------------------------------------------------
    def build(self, rng) -> None:
        """Build the pool. ``rng`` is ManiSkill's batched episode RNG (one generator per env).

        A pool of the whole split holds every object once, in catalog order; a smaller pool
        is a category-balanced draw per env (categories as evenly as the size allows).
        """
        n_env, m = self.env.num_envs, self.pool_size
        if m > len(self.specs):
            raise ValueError(f"pool_size {m} exceeds the {len(self.specs)} objects of the split")
        if m == len(self.specs):
            self.spec_index = np.tile(np.arange(m), (n_env, 1))
        else:
            self.spec_index = np.stack([self._balanced_draw(rng[i], m) for i in range(n_env)])
        base_mass = np.zeros((n_env, m))
        for k in range(m):
            parts = []
            for i in range(n_env):
                spec = self.specs[self.spec_index[i, k]]
                builder = self.scene.create_actor_builder()
                material = sapien.physx.PhysxMaterial(
                    *(2 * [float(np.mean(spec.friction_range))]), 0.0
                )
                spec.add_shapes(builder, material)
                builder.initial_pose = self._park_pose_np(k, spec)
                builder.set_scene_idxs([i])
                actor = builder.build(name=f"pool{k}_env{i}_{spec.name}")
                body = actor._bodies[0]
                spec.check_built(body)
                # Mean of the range at build; resampled per episode on CPU, fixed per env on GPU.
                mass = (
                    float(np.mean(spec.mass_range))
                    if not self.env.gpu_sim_enabled
                    else float(rng[i].uniform(*spec.mass_range))
                )
                _set_mass(body, mass)
                base_mass[i, k] = mass
                parts.append(actor)
            self.actors.append(Actor.merge(parts, name=f"pool{k}") if len(parts) > 1 else parts[0])
            if self._park_kinematic:
                parts[0]._bodies[0].kinematic = True
        self._init_tensors()

    def _balanced_draw(self, rng: np.random.RandomState, m: int) -> np.ndarray:
        """``m`` distinct objects: whole rounds over the categories in random order, one object
        of each category per round, so no category has two more objects than another."""
        by_category: dict[str, list[int]] = {}
        for index, spec in enumerate(self.specs):
            by_category.setdefault(spec.category, []).append(index)
        queues = {c: list(rng.permutation(v)) for c, v in sorted(by_category.items())}
        picked: list[int] = []
        while len(picked) < m:
            for c in rng.permutation(sorted(c for c, q in queues.items() if q)):
                if len(picked) < m:
                    picked.append(int(queues[c].pop()))
        return np.asarray(picked)

    def _init_tensors(self) -> None:
        n_env, m = self.spec_index.shape
        pts = np.zeros((n_env, m, SURFACE_POINTS, 3), np.float32)
        nrm = np.zeros_like(pts)
        half = np.zeros((n_env, m, 3), np.float32)
        rest = np.zeros((n_env, m), np.float32)
        for i in range(n_env):
            for k in range(m):
                spec = self.specs[self.spec_index[i, k]]
                pts[i, k], nrm[i, k] = spec.surface_sample()
                half[i, k] = spec.half_extents
                rest[i, k] = _rest_height(spec)
        t = lambda a: torch.as_tensor(a, device=self.device)  # noqa: E731
        self.local_points, self.local_normals, self.half_extents = t(pts), t(nrm), t(half)
        self.rest_height = t(rest)
        """[N, M] height of each object's origin above the surface it rests on."""
        self.footprint_radius = torch.linalg.norm(self.half_extents[..., :2], dim=-1)
        self.chosen = torch.zeros((n_env, self.num_active), dtype=torch.long, device=self.device)
        self.chosen[:] = torch.arange(self.num_active, device=self.device)
        self._on_table = torch.zeros((n_env, m), dtype=torch.bool, device=self.device)
        """Which pool objects were placed on the table at the last deal (the others are parked)."""
        # Pool slots of each category, per env: the target's category is drawn first.
        self._slots_by_category = []
        for i in range(n_env):
            groups: dict[str, list[int]] = {}
            for k in range(m):
                groups.setdefault(self.specs[self.spec_index[i, k]].category, []).append(k)
            self._slots_by_category.append([np.asarray(v) for _, v in sorted(groups.items())])
        self.mass = torch.zeros((n_env, m), device=self.device)
        self.friction = torch.zeros((n_env, m), device=self.device)

    def _park_pose_np(self, k: int, spec: ObjectSpec) -> sapien.Pose:
        return sapien.Pose(p=[*park_xy(k), self.floor_z + _rest_height(spec)])

    # -- reset time ---------------------------------------------------------------------------
    def deal(self, env_idx: torch.Tensor, rng) -> torch.Tensor:
        """Choose ``num_active`` distinct pool objects per reset env; the first is the target.

        The target's category is uniform over the categories in the env's pool, the object
        uniform within it; distractors are uniform over the rest of the pool.
        """
        picks = []
        for i in env_idx.cpu().numpy():
            groups = self._slots_by_category[i]
            target = int(rng[i].choice(groups[rng[i].randint(len(groups))]))
            others = np.delete(np.arange(self.pool_size), target)
            picks.append([target, *rng[i].choice(others, size=self.num_active - 1, replace=False)])
        self.chosen[env_idx] = torch.as_tensor(np.asarray(picks), device=self.device).long()
        return self.chosen[env_idx]

    def place(self, env_idx: torch.Tensor, xy: torch.Tensor, yaw: torch.Tensor) -> None:
        """Put the chosen objects at ``xy`` [b, A, 2] with ``yaw`` [b, A]; park the others.

        Only objects that come onto the table or leave it are moved (a whole-split pool has
        ~80 objects per env; setting every pose costs ~10 ms a reset).
        """
        b = len(env_idx)
        chosen = self.chosen[env_idx]  # [b, A]
        now = torch.zeros((b, self.pool_size), dtype=torch.bool, device=self.device)
        now.scatter_(1, chosen, True)
        moved = (now | self._on_table[env_idx]).any(dim=0)
        self._on_table[env_idx] = now
        for k in torch.nonzero(moved).flatten().tolist():
            actor = self.actors[k]
            if self._park_kinematic:
                actor._bodies[0].kinematic = not bool(now[0, k])
            rest = self.rest_height[env_idx, k]
            park = torch.tensor(park_xy(k), device=self.device)
            p = torch.zeros((b, 3), device=self.device)
            p[:, :2] = park
            p[:, 2] = self.floor_z + rest
            q = torch.zeros((b, 4), device=self.device)
            q[:, 0] = 1
            slot_hit = chosen == k  # [b, A]
            active = slot_hit.any(dim=1)
            if active.any():
                slot = slot_hit.float().argmax(dim=1)
                rows = torch.arange(b, device=self.device)
                p[active, :2] = xy[rows, slot][active]
                p[active, 2] = rest[active]
                q[active] = quat_from_yaw(yaw[rows, slot])[active]
            actor.set_pose(Pose.create_from_pq(p, q))

    def randomize_physics(self, env_idx: torch.Tensor, rng) -> None:
        """Draw mass and friction of the chosen objects (CPU: every episode; GPU: mass is fixed)."""
        for i in env_idx.cpu().numpy():
            for k in self.chosen[i].cpu().numpy():
                spec = self.specs[self.spec_index[i, k]]
                friction = float(rng[i].uniform(*spec.friction_range))
                mass = float(rng[i].uniform(*spec.mass_range))
                self.friction[i, k] = friction
                self.mass[i, k] = self._apply_physics(int(i), int(k), friction, mass)

    def _apply_physics(self, i: int, k: int, friction: float, mass: float) -> float:
        """Give object ``k`` of env ``i`` its drawn friction and mass; returns the mass it has."""
        body = self.actors[k]._bodies[i if self.env.gpu_sim_enabled else 0]
        material = sapien.physx.PhysxMaterial(friction, friction, 0.0)
        for shape in body.get_collision_shapes():
            shape.set_physical_material(material)
        if self.env.gpu_sim_enabled:
            return float(body.mass)
        _set_mass(body, mass)
        return mass

    # -- per step -----------------------------------------------------------------------------
    def raw_poses(self) -> torch.Tensor:
        """[N, M, 7] poses of every pool object."""
        return torch.stack([a.pose.raw_pose for a in self.actors], dim=1)

    def raw_pose_of(self, index: torch.Tensor) -> torch.Tensor:
        """[N, 7] poses of one pool object per env."""
        if self.env.num_envs == 1:
            # Straight from the SAPIEN entity: ManiSkill's Pose wrapper costs ~4x more here.
            pose = self.actors[int(index[0])]._objs[0].pose
            return torch.from_numpy(np.concatenate([pose.p, pose.q]).astype(np.float32))[None]
        return take(self.raw_poses(), index)

    def velocity_of(self, index: torch.Tensor) -> torch.Tensor:
        """[N, 3] linear velocities of one pool object per env."""
        if self.env.num_envs == 1:
            return torch.from_numpy(
                np.asarray(self.actors[int(index[0])]._bodies[0].linear_velocity, np.float32)
            )[None]
        return take(torch.stack([a.linear_velocity for a in self.actors], dim=1), index)

    def surface_of(
        self, index: torch.Tensor, raw_pose: torch.Tensor, normals: bool = False, rotation=None
    ):
        """World surface points [N, P, 3] of one pool object per env (and normals if asked)."""
        rotation = quat_to_matrix(raw_pose[:, 3:]) if rotation is None else rotation
        rot_t = rotation.transpose(-1, -2)
        # One fused call: this runs every step, and `@` then `+` costs more on the CPU.
        origin = raw_pose[:, None, :3].expand(-1, self.local_points.shape[2], -1)
        points = torch.baddbmm(origin, take(self.local_points, index), rot_t)
        if not normals:
            return points
        return points, torch.bmm(take(self.local_normals, index), rot_t)

    def spec_of(self, env: int, index: int) -> ObjectSpec:
        return self.specs[self.spec_index[env, index]]


REST_CLEARANCE = 1e-4
"""m: objects are placed this far above resting contact (the parts' bottom is exact to ~1e-6).
Placed at rest they do not fall and bounce at the start of an episode, so a seeded episode
does not depend on what the previous one left in PhysX's contact caches."""


def _rest_height(spec: ObjectSpec) -> float:
    if spec.rest_height is None:
        return float(spec.half_extents[2]) + 0.001
    return spec.rest_height + REST_CLEARANCE


def _set_mass(body, mass: float) -> None:
    """Set mass and scale the inertia with it (a uniform-density rescale keeps its shape)."""
    old = float(body.mass)
    inertia = np.asarray(body.inertia, dtype=np.float64)
    body.set_mass(mass)
    if old > 0:
        body.set_inertia((inertia * mass / old).astype(np.float32))
