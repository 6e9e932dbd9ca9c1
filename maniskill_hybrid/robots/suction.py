"""Suction-cup mechanics: ON attaches an object touching the cup, OFF lets it go.

Contact forces read zero until shapes interpenetrate, so the gate is geometric: the nearest of
the object's sampled surface points must lie within ``attach_distance`` of the cup's face (a
disk of ``face_radius`` around the tip, so a tilted cup attaches when its rim touches), and the
surface there must face the cup (its normal within ``max_angle_deg`` of the cup axis,
reversed), as a real cup cannot seal on a face it meets edge-on.

Two ways to hold what is attached, behind one interface:

- ``"drive"`` (CPU): a PhysX drive with all limits zero is created between tip and object at
  attach time and removed at release. The hold is rigid and the arm carries the load.
- ``"kinematic"`` (CPU and GPU): drive setters are before-GPU-init and not batched, so a drive
  cannot be toggled per env. Instead, after every physics substep the held objects are set to
  the tip pose times the grasp offset, with the tip's velocities, under a batched mask.
"""

from __future__ import annotations

import math

import sapien
import torch
from mani_skill.utils.structs.pose import Pose

from ..geometry import quat_conj, quat_mul, quat_rotate, quat_to_matrix
from ..objects.pool import ObjectPool
from .cup import CUP_BELLOW

SUCTION_MODES = ("drive", "kinematic")
HELD_POSITION_ITERATIONS = 60
HELD_VELOCITY_ITERATIONS = 8


def face_distance(gaps: torch.Tensor, axis: torch.Tensor, radius: float) -> torch.Tensor:
    """[N, P] distance of points (``gaps`` [N, P, 3] from the tip) to the cup's face: a disk of
    ``radius`` around the tip, normal to the cup ``axis`` [N, 3]. A tilted cup touches a flat
    surface with its rim first, up to radius x sin(tilt) before the tip would; measured from
    the tip alone, a cup tilted by more than ~18 degrees could never come within 5 mm."""
    axial = (gaps * axis[:, None, :]).sum(-1)
    radial = torch.linalg.norm(gaps - axial[..., None] * axis[:, None, :], dim=-1)
    return torch.sqrt(axial**2 + (radial - radius).clamp(min=0) ** 2)


class SuctionCup:
    """Batched suction state and the attach / release logic for one arm."""

    modes: tuple[str, ...] = SUCTION_MODES
    """How this simulator can hold what is attached (a PyBullet twin adds its own)."""

    def __init__(
        self,
        env,
        arm,
        pool: ObjectPool,
        mode: str,
        attach_distance: float = 0.005,
        max_angle_deg: float = 60.0,
        face_radius: float = CUP_BELLOW[0],
    ):
        if mode not in self.modes:
            raise ValueError(f"Unknown suction mode {mode!r}; allowed: {self.modes}")
        if mode == "drive" and env.gpu_sim_enabled:
            raise ValueError(
                "suction mode 'drive' needs physx_cpu; use 'kinematic' under GPU simulation"
            )
        self.env, self.pool, self.mode = env, pool, mode
        self.arm, self.tip = arm, arm.tip
        self.attach_distance = attach_distance
        self.face_radius = face_radius
        """m: the cup's face is a disk of this radius around the tip; 0 measures from the tip."""
        self.min_cos = math.cos(math.radians(max_angle_deg))
        n, dev = env.num_envs, env.device
        self.held = torch.full((n,), -1, dtype=torch.long, device=dev)
        """Pool index of the held object per env, -1 when nothing is held."""
        self.released = torch.zeros(n, dtype=torch.bool, device=dev)
        """True once an object has been let go in this episode."""
        self.let_go = torch.zeros(n, dtype=torch.bool, device=dev)
        """True where the last command let go of a held object: the step of a release, read by
        the reward's ``drop`` term. Not part of the saved state (a restored state is no release)."""
        self.command = torch.zeros(n, device=dev)
        """The last suction command (0/1, or the raw value of a flat action)."""
        self.grasp_pose = torch.zeros((n, 7), device=dev)
        """Held object's pose in the tip frame (p, wxyz)."""
        self.grasp_pose[:, 3] = 1
        self._bounding_radius = torch.linalg.norm(pool.half_extents, dim=-1)  # [N, M]
        self._drives: dict[int, tuple] = {}
        self._saved_iterations: dict[int, tuple[int, int]] = {}

    @property
    def attached(self) -> torch.Tensor:
        return self.held >= 0

    # -- lifecycle ------------------------------------------------------------------------------
    def reset(self, env_idx: torch.Tensor) -> None:
        for i in env_idx.tolist():
            self._remove_drive(i)
        self.held[env_idx] = -1
        self.released[env_idx] = False
        self.let_go[env_idx] = False
        self.command[env_idx] = 0
        self.grasp_pose[env_idx] = torch.tensor(
            [0, 0, 0, 1, 0, 0, 0], dtype=torch.float32, device=self.grasp_pose.device
        )

    def apply(self, on: torch.Tensor, command: torch.Tensor, candidates: torch.Tensor) -> None:
        """Act on a command before the physics of a control step.

        ``on`` [N] bool, ``command`` [N] the raw command (for the observation), ``candidates``
        [N, A] the pool indices that may be picked up (the objects on the table).
        """
        self.command = command.to(self.command.dtype)
        release = ~on & self.attached
        self.let_go = release
        if release.any():
            for i in torch.nonzero(release).flatten().tolist():
                self._remove_drive(i)
            self.held[release] = -1
            self.released |= release
        want = on & ~self.attached
        if want.any():
            self._try_attach(want, candidates)

    def _try_attach(self, want: torch.Tensor, candidates: torch.Tensor) -> None:
        tip = self.arm.tip_raw_pose()
        # Cheap pre-test on bounding spheres: most commands come far from every object.
        n, num = candidates.shape
        poses = torch.stack(
            [self.pool.raw_pose_of(candidates[:, a]) for a in range(num)], dim=1
        )  # [N, A, 7]
        radius = self._bounding_radius.gather(1, candidates)
        centre_gap = torch.linalg.norm(poses[..., :3] - tip[:, None, :3], dim=-1) - radius
        near = want[:, None] & (centre_gap <= self.attach_distance + self.face_radius)  # [N, A]
        if not near.any():
            return
        axis = quat_to_matrix(tip[:, 3:])[:, :, 2]
        best_dist = torch.full((n,), float("inf"), device=tip.device)
        best = torch.full((n,), -1, dtype=torch.long, device=tip.device)
        for a in torch.nonzero(near.any(dim=0)).flatten().tolist():
            index = candidates[:, a]
            points, normals = self.pool.surface_of(index, poses[:, a], normals=True)
            dist = face_distance(points - tip[:, None, :3], axis, self.face_radius)  # [N, P]
            facing = (normals * -axis[:, None, :]).sum(-1) >= self.min_cos
            nearest = (
                torch.where(facing, dist, torch.full_like(dist, float("inf"))).min(dim=1).values
            )
            better = near[:, a] & (nearest < best_dist)
            best_dist = torch.where(better, nearest, best_dist)
            best = torch.where(better, index, best)
        grab = best_dist <= self.attach_distance
        for i in torch.nonzero(grab).flatten().tolist():
            k = int(best[i])
            obj = poses[i, (candidates[i] == k).nonzero()[0, 0]]
            q_inv = quat_conj(tip[i, 3:])
            rel_p = quat_rotate(q_inv, obj[:3] - tip[i, :3])
            rel_q = quat_mul(q_inv, obj[3:])
            self.grasp_pose[i] = torch.cat([rel_p, rel_q])
            self.held[i] = k
            if self.mode != "kinematic":  # a joint holds it (a drive, a constraint)
                self._create_drive(i, k)

    # -- holding --------------------------------------------------------------------------------
    def _create_drive(self, env_i: int, k: int) -> None:
        sub_scene = self.env.scene.sub_scenes[env_i]
        tip_body = self.tip._objs[env_i]
        obj_body = self.pool.actors[k]._bodies[env_i if self.env.num_envs > 1 else 0]
        g = self.grasp_pose[env_i].cpu().numpy()
        drive = sub_scene.create_drive(
            tip_body, sapien.Pose(p=g[:3], q=g[3:]), obj_body, sapien.Pose()
        )
        for setter in (drive.set_limit_x, drive.set_limit_y, drive.set_limit_z):
            setter(0, 0)
        drive.set_limit_twist(0, 0)
        drive.set_limit_cone(0, 0)
        # The default solver iterations let a 0.6 kg load swing ~2.5 mm off the cup under
        # full-speed joint motion; 60/8 on the held body alone brings that to ~0.6 mm.
        self._saved_iterations[env_i] = (
            obj_body.solver_position_iterations,
            obj_body.solver_velocity_iterations,
        )
        obj_body.set_solver_position_iterations(HELD_POSITION_ITERATIONS)
        obj_body.set_solver_velocity_iterations(HELD_VELOCITY_ITERATIONS)
        self._drives[env_i] = (drive, obj_body)

    def _remove_drive(self, env_i: int) -> None:
        entry = self._drives.pop(env_i, None)
        if entry is not None:
            drive, body = entry
            drive.entity.remove_component(drive)
            position, velocity = self._saved_iterations.pop(env_i)
            body.set_solver_position_iterations(position)
            body.set_solver_velocity_iterations(velocity)

    def after_substep(self) -> None:
        """Kinematic hold: after every physics substep, put held objects back on the tip.

        Snapping after (not before) the substep leaves the object exactly at its grasp pose
        whenever the task reads the state; with the tip's velocities it also moves right during
        the next substep, so its contacts with other bodies stay physical. Under GPU
        simulation the substep's results are fetched first (ManiSkill fetches only once per
        control step) and the edited rows applied back.
        """
        if self.mode != "kinematic" or not self.attached.any():
            return
        px = self.env.scene.px
        if self.env.gpu_sim_enabled:
            px.gpu_fetch_rigid_dynamic_data()
            px.gpu_fetch_articulation_link_pose()
            px.gpu_fetch_articulation_link_velocity()
        tip = self.arm.tip_raw_pose()
        q = quat_mul(tip[:, 3:], self.grasp_pose[:, 3:])
        p = tip[:, :3] + quat_rotate(tip[:, 3:], self.grasp_pose[:, :3])
        ang = self.tip.angular_velocity
        lin = self.tip.linear_velocity + torch.cross(ang, p - tip[:, :3], dim=-1)
        # Only the held objects (a whole-split pool has ~80 per env; this runs every substep).
        for k in torch.unique(self.held[self.held >= 0]).tolist():
            actor = self.pool.actors[k]
            mask = self.held == k
            if self.env.num_envs == 1:
                actor.set_pose(Pose.create_from_pq(p, q))
                actor.set_linear_velocity(lin)
                actor.set_angular_velocity(ang)
                continue
            raw = actor.pose.raw_pose.clone()
            raw[mask] = torch.cat([p, q], dim=-1)[mask]
            v = actor.linear_velocity.clone()
            w = actor.angular_velocity.clone()
            v[mask], w[mask] = lin[mask], ang[mask]
            actor.set_pose(Pose.create(raw))
            actor.set_linear_velocity(v)
            actor.set_angular_velocity(w)
        if self.env.gpu_sim_enabled:
            px.gpu_apply_rigid_dynamic_data()

    # -- state ----------------------------------------------------------------------------------
    def get_state(self) -> dict[str, torch.Tensor]:
        return {
            "held": self.held[:, None].clone(),
            "released": self.released[:, None].clone(),
            "command": self.command[:, None].clone(),
            "grasp_pose": self.grasp_pose.clone(),
        }

    def set_state(
        self, state: dict[str, torch.Tensor], env_idx: torch.Tensor | None = None
    ) -> None:
        """Restore the suction state; drives are re-created to match on CPU."""
        if env_idx is None:
            env_idx = torch.arange(self.env.num_envs, device=self.held.device)
        for i in env_idx.tolist():
            self._remove_drive(i)
        self.let_go[env_idx] = False
        for key, dst in (
            ("held", self.held),
            ("released", self.released),
            ("command", self.command),
            ("grasp_pose", self.grasp_pose),
        ):
            src = torch.as_tensor(state[key], device=dst.device)
            src = src if src.shape[0] == len(env_idx) else src[env_idx]
            dst[env_idx] = src.reshape(len(env_idx), *dst.shape[1:]).to(dst.dtype)
        if self.mode != "kinematic":  # a joint holds it (a drive, a constraint)
            for i in env_idx.tolist():
                if int(self.held[i]) >= 0:
                    self._create_drive(i, int(self.held[i]))
