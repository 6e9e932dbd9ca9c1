"""A pool of objects loaded once and re-dealt at every reset.

Rebuilding a SAPIEN scene costs 0.4-0.8 s, so the task never reconfigures per episode.
Instead the pool builds ``pool_size`` objects per parallel env at load time; each reset
chooses ``num_active`` of them (the first is the target), and the task places those on the
table while the rest are parked on the floor far from the robot, every object at the height
where its convex parts rest (``rest_height``), so nothing falls or bounces at the start of an
episode. Under GPU simulation every parallel env holds its own draw of objects: pool slot
``k`` is one merged :class:`Actor` whose per-env bodies may be different objects.
"""

from __future__ import annotations

import numpy as np
import sapien
import torch
from mani_skill.utils.structs.actor import Actor
from mani_skill.utils.structs.pose import Pose

from ..geometry import quat_from_yaw, quat_to_matrix
from .catalog import SURFACE_POINTS, ObjectSpec

PARK_ORIGIN = (3.0, 3.0)
"""Where unused objects rest, on the floor, far outside every arm's reach."""
PARK_SPACING = 0.4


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

    def __init__(self, env, specs: list[ObjectSpec], pool_size: int, num_active: int, floor_z: float):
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

    # -- load time ----------------------------------------------------------------------------
    def build(self, rng) -> None:
        """Build the pool. ``rng`` is ManiSkill's batched episode RNG (one generator per env)."""
        n_env, m = self.env.num_envs, self.pool_size
        replace = m > len(self.specs)
        self.spec_index = np.stack(
            [rng[i].choice(len(self.specs), size=m, replace=replace) for i in range(n_env)]
        )
        if not self.env.gpu_sim_enabled and n_env == 1:
            self.spec_index[:] = self.spec_index[0]
        base_mass = np.zeros((n_env, m))
        for k in range(m):
            parts = []
            for i in range(n_env):
                spec = self.specs[self.spec_index[i, k]]
                builder = self.scene.create_actor_builder()
                material = sapien.physx.PhysxMaterial(*(2 * [float(np.mean(spec.friction_range))]), 0.0)
                spec.add_shapes(builder, material)
                builder.initial_pose = self._park_pose_np(k, spec)
                builder.set_scene_idxs([i])
                actor = builder.build(name=f"pool{k}_env{i}_{spec.name}")
                body = actor._bodies[0]
                spec.check_built(body)
                # Mean of the range at build; resampled per episode on CPU, fixed per env on GPU.
                mass = float(np.mean(spec.mass_range)) if not self.env.gpu_sim_enabled else float(rng[i].uniform(*spec.mass_range))
                _set_mass(body, mass)
                base_mass[i, k] = mass
                parts.append(actor)
            self.actors.append(Actor.merge(parts, name=f"pool{k}") if len(parts) > 1 else parts[0])
        self._init_tensors()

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
        self.mass = torch.zeros((n_env, m), device=self.device)
        self.friction = torch.zeros((n_env, m), device=self.device)

    def _park_pose_np(self, k: int, spec: ObjectSpec) -> sapien.Pose:
        x = PARK_ORIGIN[0] + PARK_SPACING * k
        return sapien.Pose(p=[x, PARK_ORIGIN[1], self.floor_z + _rest_height(spec)])

    # -- reset time ---------------------------------------------------------------------------
    def deal(self, env_idx: torch.Tensor, rng) -> torch.Tensor:
        """Choose ``num_active`` distinct pool objects per reset env; the first is the target."""
        idx = env_idx.cpu().numpy()
        picks = np.stack([rng[i].choice(self.pool_size, size=self.num_active, replace=False) for i in idx])
        self.chosen[env_idx] = torch.as_tensor(picks, device=self.device)
        return self.chosen[env_idx]

    def place(self, env_idx: torch.Tensor, xy: torch.Tensor, yaw: torch.Tensor) -> None:
        """Put the chosen objects at ``xy`` [b, A, 2] with ``yaw`` [b, A]; park the others."""
        b = len(env_idx)
        chosen = self.chosen[env_idx]  # [b, A]
        for k, actor in enumerate(self.actors):
            rest = self.rest_height[env_idx, k]
            park = torch.tensor([PARK_ORIGIN[0] + PARK_SPACING * k, PARK_ORIGIN[1]], device=self.device)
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
                body = self.actors[k]._bodies[i if self.env.gpu_sim_enabled else 0]
                material = sapien.physx.PhysxMaterial(friction, friction, 0.0)
                for shape in body.get_collision_shapes():
                    shape.set_physical_material(material)
                self.friction[i, k] = friction
                if not self.env.gpu_sim_enabled:
                    _set_mass(body, mass)
                    self.mass[i, k] = mass
                else:
                    self.mass[i, k] = float(body.mass)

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
            return torch.from_numpy(np.asarray(self.actors[int(index[0])]._bodies[0].linear_velocity, np.float32))[None]
        return take(torch.stack([a.linear_velocity for a in self.actors], dim=1), index)

    def surface_of(self, index: torch.Tensor, raw_pose: torch.Tensor, normals: bool = False, rotation=None):
        """World surface points [N, P, 3] of one pool object per env (and normals if asked)."""
        rotation = quat_to_matrix(raw_pose[:, 3:]) if rotation is None else rotation
        rot_t = rotation.transpose(-1, -2)
        points = take(self.local_points, index) @ rot_t + raw_pose[:, None, :3]
        if not normals:
            return points
        return points, take(self.local_normals, index) @ rot_t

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
