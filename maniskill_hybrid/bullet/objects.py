"""The object library in PyBullet: the committed convex parts as one compound body per object.

:class:`BulletPool` is an :class:`~maniskill_hybrid.objects.pool.ObjectPool` (the same dealing,
surface samples, extents and rest heights, so one seed deals the same objects in both
simulators) whose bodies are PyBullet multibodies. Only the dealt objects exist in the world:
a reset removes the last episode's bodies and creates this one's from cached collision
shapes, which costs less than keeping ~80 parked bodies in the broadphase.

Departures from the SAPIEN build, both from what PyBullet offers: the visual is the convex
parts in the object's colour (PyBullet reads no ``.glb``), and the centre of mass is the
origin of the object's canonical frame (the centre of its bounding box) rather than the
parts' own centroid, because PyBullet reports a body's pose at its centre of mass.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import torch
import trimesh

from ..geometry import quat_from_yaw
from ..io import write_cached
from ..objects.catalog import AssetError, ObjectSpec
from ..objects.pool import ObjectPool
from .client import pb


def convex_parts(spec: ObjectSpec) -> list[trimesh.Trimesh]:
    """The convex parts of ``spec``'s collision file (its connected components)."""
    mesh = trimesh.load(spec.collision_path, force="mesh", process=False)
    parts = mesh.split(only_watertight=False)
    if len(parts) == 0:
        raise AssetError(f"Object {spec.name!r}: no convex parts in {spec.collision_path}")
    for part in parts:
        part.apply_scale(np.asarray(spec.scale))
    return list(parts)


def parts_obj(spec: ObjectSpec) -> Path:
    """An OBJ file of ``spec``'s convex parts, one ``o`` group each, in the user cache folder.

    PyBullet reads a mesh file with several groups as a compound of their convex hulls, which
    is what the SAPIEN build makes of the same parts. Keyed by content: processes agree."""
    lines, offset = [], 1
    for i, part in enumerate(convex_parts(spec)):
        lines.append(f"o part{i}")
        lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in part.vertices]
        lines += [f"f {a + offset} {b + offset} {c + offset}" for a, b, c in part.faces]
        offset += len(part.vertices)
    text = "\n".join(lines) + "\n"
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    return write_cached(f"bullet/{spec.name}_{digest}.obj", text)


class BulletPool(ObjectPool):
    """Dealt objects as PyBullet bodies; everything else as in the SAPIEN pool."""

    def __init__(self, env, specs, pool_size, num_active, floor_z, client: int):
        super().__init__(env, specs, pool_size, num_active, floor_z)
        self.client = client
        self._shapes: dict[int, tuple[int, int]] = {}
        self.bodies: dict[int, int] = {}
        """Pool slot -> PyBullet body id, for the objects on the table this episode."""

    def build(self, rng) -> None:
        n_env, m = self.env.num_envs, self.pool_size
        if m == len(self.specs):
            self.spec_index = np.tile(np.arange(m), (n_env, 1))
        else:
            self.spec_index = np.stack([self._balanced_draw(rng[i], m) for i in range(n_env)])
        self._init_tensors()

    def _shape_of(self, k: int) -> tuple[int, int]:
        """Collision and visual shape ids of pool slot ``k`` (made once, reused every episode)."""
        if k not in self._shapes:
            spec = self.spec_of(0, k)
            path = str(parts_obj(spec))
            collision = pb.createCollisionShape(
                pb.GEOM_MESH, fileName=path, physicsClientId=self.client
            )
            visual = pb.createVisualShape(
                pb.GEOM_MESH, fileName=path, rgbaColor=list(spec.color), physicsClientId=self.client
            )
            if collision < 0:
                raise AssetError(f"Object {spec.name!r}: PyBullet could not read {path}")
            self._shapes[k] = (collision, visual)
        return self._shapes[k]

    def place(self, env_idx: torch.Tensor, xy: torch.Tensor, yaw: torch.Tensor) -> None:
        for body in self.bodies.values():
            pb.removeBody(body, physicsClientId=self.client)
        self.bodies = {}
        chosen = self.chosen[0].tolist()
        q = quat_from_yaw(yaw[0])  # [A, 4] wxyz
        for a, k in enumerate(chosen):
            collision, visual = self._shape_of(k)
            w, x, y, z = q[a].tolist()
            self.bodies[k] = pb.createMultiBody(
                baseMass=float(np.mean(self.spec_of(0, k).mass_range)),
                baseCollisionShapeIndex=collision,
                baseVisualShapeIndex=visual,
                basePosition=[
                    float(xy[0, a, 0]),
                    float(xy[0, a, 1]),
                    float(self.rest_height[0, k]),
                ],
                baseOrientation=[x, y, z, w],
                physicsClientId=self.client,
            )

    def _apply_physics(self, i: int, k: int, friction: float, mass: float) -> float:
        pb.changeDynamics(
            self.bodies[k], -1, mass=mass, lateralFriction=friction, physicsClientId=self.client
        )
        return mass

    def body_slot(self, body: int) -> int | None:
        """The pool slot of a PyBullet body id, or None for anything else."""
        for k, b in self.bodies.items():
            if b == body:
                return k
        return None

    def raw_pose_of(self, index: torch.Tensor) -> torch.Tensor:
        p, (x, y, z, w) = pb.getBasePositionAndOrientation(
            self.bodies[int(index[0])], physicsClientId=self.client
        )
        return torch.tensor([[*p, w, x, y, z]], dtype=torch.float32)

    def velocity_of(self, index: torch.Tensor) -> torch.Tensor:
        v, _ = pb.getBaseVelocity(self.bodies[int(index[0])], physicsClientId=self.client)
        return torch.tensor([v], dtype=torch.float32)
