"""The PyBullet backend of the hybrid suction tasks: a plain gymnasium env, headless, on the CPU.

:class:`BulletTaskEnv` provides what :class:`~maniskill_hybrid.tasks.core.TaskCore` reads
(tip pose, joints, contacts, objects, suction) from a PyBullet world built like the SAPIEN
scene: the table top at z = 0, the floor ``TABLE_HEIGHT`` below, the arm's base at the same
pose, 100 Hz physics under a 20 Hz controller. The task files' rules (``PickTask`` ...) are
mixed in unchanged, so drawing a scene, success, failure, every reward term and the
observation are computed by the same code as on SAPIEN. One env per process; observations
are float32 numpy vectors, infos hold numpy scalars.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch

from .. import rewards
from ..robots import DEFAULT_ROBOT, robot_class
from ..spaces import action_spaces, parse_action
from ..tasks.core import TABLE_HEIGHT, TaskCore
from ..tasks.move import MoveTask
from ..tasks.pick import PickTask
from ..tasks.put import PutTask
from ..tasks.reach import ReachTask
from .arm import BulletArm
from .client import pb
from .objects import BulletPool
from .suction import BulletContacts, BulletSuctionCup

SIM_FREQ, CONTROL_FREQ = 100, 20
PHYSICS_SUBSTEPS, CONSTRAINT_ERP = 4, 0.8
BUILD_SEED = 2022
"""ManiSkill's fixed main seed, with which it builds a scene (its `_set_main_rng`)."""
TABLE_CENTRE = (-0.12, 0.0, -TABLE_HEIGHT / 2)
TABLE_HALF = (1.209 / 2, 2.418 / 2, TABLE_HEIGHT / 2)
"""The box ManiSkill's ``TableSceneBuilder`` collides with, turned as it turns it."""
OBS_MODES = ("state",)
REWARD_MODES = rewards.REWARD_MODES
RENDER_MODES = ("rgb_array",)


class BulletTaskEnv(TaskCore, gym.Env):
    """Base of the PyBullet tasks; each task mixes its rules in before this class."""

    metadata: ClassVar[dict] = {"render_modes": list(RENDER_MODES), "render_fps": CONTROL_FREQ}
    num_envs = 1
    device = torch.device("cpu")
    gpu_sim_enabled = False
    scene = None

    def __init__(
        self,
        robot_uids: str = DEFAULT_ROBOT,
        object_split: str = "train",
        num_distractors: int = 3,
        pool_size: int | None = None,
        robot_init_qpos_noise: float = 0.02,
        suction_mode: str | None = None,
        reward_weights: rewards.RewardWeights | dict | None = None,
        action_space_format: str = "dict",
        time_limit: int | None = None,
        failure_keeps_shaping: bool = False,
        reward_form: str = "progress",
        velocity_form: str = "toward_goal",
        terminate_on: Sequence[str] | None = None,
        collision_contacts: Sequence[str] | None = None,
        obs_mode: str = "state",
        reward_mode: str = "dense",
        render_mode: str | None = None,
    ):
        for name, value, allowed in (
            ("obs_mode", obs_mode, OBS_MODES),
            ("reward_mode", reward_mode, REWARD_MODES),
            ("render_mode", render_mode, (None, *RENDER_MODES)),
        ):
            if value not in allowed:
                raise ValueError(f"Unknown {name} {value!r}; allowed: {allowed}")
        uid = self._configure(
            robot_uids=robot_uids,
            object_split=object_split,
            num_distractors=num_distractors,
            pool_size=pool_size,
            robot_init_qpos_noise=robot_init_qpos_noise,
            suction_mode=suction_mode,
            suction_modes=BulletSuctionCup.modes,
            reward_weights=reward_weights,
            action_space_format=action_space_format,
            time_limit=time_limit,
            failure_keeps_shaping=failure_keeps_shaping,
            reward_form=reward_form,
            velocity_form=velocity_form,
            terminate_on=terminate_on,
            collision_contacts=collision_contacts,
        )
        self.reward_mode, self.render_mode = reward_mode, render_mode
        self.arm_class = robot_class(uid)
        self.client = pb.connect(pb.DIRECT)
        pb.setGravity(0, 0, -9.81, physicsClientId=self.client)
        pb.setTimeStep(1.0 / SIM_FREQ, physicsClientId=self.client)
        # Pairs sorted by body, not by creation order: the same seed steps alike after any history.
        # Each 100 Hz step in 4 substeps, and constraint errors corrected at 0.8 a substep
        # (PyBullet's default 0.2): a 0.6 kg object then slips < 1 mm on the cup under
        # full-speed motion instead of ~3 cm (benchmarks/parity.py --sections slip).
        pb.setPhysicsEngineParameter(
            deterministicOverlappingPairs=1,
            numSubSteps=PHYSICS_SUBSTEPS,
            erp=CONSTRAINT_ERP,
            physicsClientId=self.client,
        )
        self._build_world()
        self.agent = BulletArm(self.client, self.arm_class, self.task_cfg.base_pose, CONTROL_FREQ)
        self.pool = BulletPool(
            self,
            self.object_specs,
            self.pool_size,
            self.num_distractors + 1,
            floor_z=-TABLE_HEIGHT,
            client=self.client,
        )
        # ManiSkill builds its scene with the episode RNG seeded 2022 (its fixed main seed), so
        # a small pool holds the same objects on both backends, and unseeded resets repeat
        # from process to process on both.
        self._rng = np.random.RandomState(BUILD_SEED)
        self.pool.build([self._rng])
        self.suction = BulletSuctionCup(self, self.agent, self.pool)
        self.contacts = BulletContacts(
            self.client, self.agent, {self._table, self._floor}, self.pool
        )
        self.elapsed_steps = torch.zeros(1, dtype=torch.int32)
        self._init_task_buffers()
        self._goal_body = self._build_goal_marker()
        self.action_space = action_spaces(self.agent.dof, 1, action_space_format)[0]
        # The observation's size comes from a first scene, drawn from a throw-away RNG so
        # that the first unseeded reset draws from this env's own.
        self._draw_episode(torch.zeros(1, dtype=torch.long), [np.random.RandomState(0)])
        obs_dim = self._observation(self.evaluate()).shape[0]
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)

    # ------------------------------------------------------------------------------------------
    # World
    # ------------------------------------------------------------------------------------------
    def _build_world(self) -> None:
        c = self.client
        table = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=TABLE_HALF, physicsClientId=c)
        look = pb.createVisualShape(
            pb.GEOM_BOX, halfExtents=TABLE_HALF, rgbaColor=[0.76, 0.6, 0.42, 1], physicsClientId=c
        )
        self._table = pb.createMultiBody(0, table, look, TABLE_CENTRE, physicsClientId=c)
        floor = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self._floor = pb.createMultiBody(0, floor, -1, [0, 0, -TABLE_HEIGHT], physicsClientId=c)

    def _build_goal_marker(self) -> int | None:
        marker = self.goal_marker
        if marker is None:
            return None
        if marker.shape == "sphere":
            look = pb.createVisualShape(
                pb.GEOM_SPHERE,
                radius=marker.radius,
                rgbaColor=list(marker.color),
                physicsClientId=self.client,
            )
        else:
            look = pb.createVisualShape(
                pb.GEOM_CYLINDER,
                radius=marker.radius,
                length=0.002,
                rgbaColor=[*marker.color[:3], 0.8],
                physicsClientId=self.client,
            )
        return pb.createMultiBody(0, -1, look, [0, 0, 0.3], physicsClientId=self.client)

    # ------------------------------------------------------------------------------------------
    # What TaskCore reads and sets
    # ------------------------------------------------------------------------------------------
    def _tip_pose(self) -> torch.Tensor:
        return self.agent.tip_raw_pose()

    def _qpos(self) -> torch.Tensor:
        return torch.from_numpy(self.agent.qpos())[None]

    def _joint_limits(self) -> torch.Tensor:
        return torch.as_tensor(self.agent.limits, dtype=torch.float32)

    def _joint_target(self) -> torch.Tensor:
        return torch.as_tensor(self.agent.target, dtype=torch.float32)[None]

    def _tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        return self.agent.jacobian(q)

    def _reset_arm(self, env_idx: torch.Tensor, qpos: torch.Tensor) -> None:
        self.agent.reset(qpos[0].numpy())

    def _show_goal(self, env_idx: torch.Tensor) -> None:
        if self._goal_body is not None:
            p = self._marker_position(self.goal_pos)[0].tolist()
            pb.resetBasePositionAndOrientation(
                self._goal_body, p, [0, 0, 0, 1], physicsClientId=self.client
            )

    # ------------------------------------------------------------------------------------------
    # gymnasium API
    # ------------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        self._check_seed(seed)
        if options:
            raise ValueError(f"Unknown reset option(s) {sorted(options)}; allowed: []")
        if isinstance(seed, (list, tuple, np.ndarray)):  # one env: ManiSkill takes [seed]
            if len(seed) != 1:
                raise ValueError(f"reset seed: one env takes one seed, got {len(seed)}: {seed!r}")
            seed = seed[0]
        seed = None if seed is None else int(seed)  # gymnasium wants a Python int
        super().reset(seed=seed)
        if seed is not None:
            # ManiSkill's episode RNG for one env is RandomState(seed): the same draws follow.
            self._rng = np.random.RandomState(seed)
        env_idx = torch.zeros(1, dtype=torch.long)
        self._draw_episode(env_idx, [self._rng])
        self.elapsed_steps[:] = 0
        info = self.evaluate()
        self._prev_potential = self._next_potential.clone()
        return self._observation(info), self._numpy_info(info)

    def step(self, action):
        parsed = parse_action(action, self.agent.dof, 1, self.device)
        self.suction.apply(parsed.suction_on, parsed.suction_command, self.pool.chosen)
        self._current_action = torch.cat([parsed.joint_vel, parsed.suction_command[:, None]], dim=1)
        self.agent.command(parsed.joint_vel[0].numpy())
        for _ in range(SIM_FREQ // CONTROL_FREQ):
            pb.stepSimulation(physicsClientId=self.client)
        self.elapsed_steps += 1
        self._qpos_history = torch.cat([self._qpos_history[:, 1:], self._qpos()[:, None]], dim=1)
        self._action_history = torch.cat(
            [self._action_history[:, 1:], self._current_action[:, None]], dim=1
        )
        info = self.evaluate()
        obs = self._observation(info)
        reward = self._reward(info)
        terminated = bool(info["success"][0] | info["fail"][0])
        self._prev_potential = self._next_potential.clone()
        return obs, reward, terminated, False, self._numpy_info(info)

    def _observation(self, info: dict) -> np.ndarray:
        # ManiSkill's "state" flattens dict(agent=..., extra=...) in insertion order.
        parts = [*self._get_obs_agent().values(), *self._get_obs_extra(info).values()]
        return torch.cat([p.reshape(1, -1).float() for p in parts], dim=1)[0].numpy()

    def _reward(self, info: dict) -> float:
        if self.reward_mode == "none":
            return 0.0
        if self.reward_mode == "sparse":
            return float(self.compute_sparse_reward(None, None, info)[0])
        if self.reward_mode == "normalized_dense":
            return float(self.compute_normalized_dense_reward(None, None, info)[0])
        return float(self.compute_dense_reward(None, None, info)[0])

    def _numpy_info(self, info: dict[str, Any]) -> dict[str, Any]:
        """Per-env [1, ...] tensors to numpy values of one env, with ManiSkill's step count."""
        info = {**info, "elapsed_steps": self.elapsed_steps}
        return {
            k: (v[0].numpy().copy() if isinstance(v, torch.Tensor) else v) for k, v in info.items()
        }

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        view = pb.computeViewMatrix([0.3, 0.55, 0.5], [-0.2, 0.0, 0.05], [0, 0, 1])
        proj = pb.computeProjectionMatrixFOV(np.degrees(1.0), 1.0, 0.01, 100)
        _, _, rgba, _, _ = pb.getCameraImage(
            512, 512, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.client
        )
        return np.asarray(rgba, np.uint8).reshape(512, 512, 4)[..., :3]

    def close(self):
        if getattr(self, "client", None) is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None


class BulletReachEnv(ReachTask, BulletTaskEnv):
    """HybridReach-v1 on PyBullet (``HybridReachEnv``'s rules and docs)."""


class BulletPickEnv(PickTask, BulletTaskEnv):
    """HybridPick-v1 on PyBullet (``HybridPickEnv``'s rules and docs)."""


class BulletMoveEnv(MoveTask, BulletTaskEnv):
    """HybridMove-v1 on PyBullet (``HybridMoveEnv``'s rules and docs)."""


class BulletPutEnv(PutTask, BulletTaskEnv):
    """HybridPut-v1 on PyBullet (``HybridPutEnv``'s rules and docs)."""
