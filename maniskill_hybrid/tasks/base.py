"""The SAPIEN (ManiSkill) backend of the hybrid suction tasks: scene, robot, physics, stepping.

What a task is (drawing a scene, failure, success, reward terms, observation) lives in
``core.py`` and is shared with the PyBullet twins (``maniskill_hybrid.bullet``). Each task file
(reach.py, pick.py, move.py, put.py) holds its rules as a ``TaskCore`` subclass and registers
the ManiSkill env made of those rules and this class. Saving and restoring state is in
``state.py``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import gymnasium as gym
import numpy as np
import sapien
import torch
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.building import actors
from mani_skill.utils.scene_builder.table import TableSceneBuilder
from mani_skill.utils.structs.pose import Pose
from mani_skill.utils.structs.types import GPUMemoryConfig, SimConfig

from .. import rewards
from ..contacts import ContactMonitor
from ..objects.pool import ObjectPool
from ..robots import DEFAULT_ROBOT, ROBOTS, SuctionArm, robot_class
from ..robots.suction import SUCTION_MODES, SuctionCup
from ..spaces import action_spaces, parse_action
from .checks import check_maniskill_kwargs
from .core import FAIL_REASONS, HISTORY, MAX_DISTRACTORS, TABLE_HEIGHT, TaskCore
from .state import TaskStateMixin

__all__ = ["FAIL_REASONS", "HISTORY", "MAX_DISTRACTORS", "TABLE_HEIGHT", "HybridTaskEnv"]


class HybridTaskEnv(TaskCore, TaskStateMixin, BaseEnv):
    """Base of the hybrid suction tasks on ManiSkill; not registered itself."""

    SUPPORTED_ROBOTS: ClassVar[list[str]] = sorted(ROBOTS) + sorted(
        cls.uid for cls in ROBOTS.values()
    )
    SUPPORTED_REWARD_MODES = rewards.REWARD_MODES
    agent: SuctionArm

    def __init__(
        self,
        *args,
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
        **kwargs,
    ):
        check_maniskill_kwargs(kwargs)
        uid = self._configure(
            robot_uids=robot_uids,
            object_split=object_split,
            num_distractors=num_distractors,
            pool_size=pool_size,
            robot_init_qpos_noise=robot_init_qpos_noise,
            suction_mode=suction_mode,
            suction_modes=SUCTION_MODES,
            reward_weights=reward_weights,
            action_space_format=action_space_format,
            time_limit=time_limit,
            failure_keeps_shaping=failure_keeps_shaping,
            reward_form=reward_form,
            velocity_form=velocity_form,
            terminate_on=terminate_on,
            collision_contacts=collision_contacts,
        )
        self.arm_class = robot_class(uid)
        super().__init__(*args, robot_uids=uid, **kwargs)
        self._signed_weights = self._signed_weights.to(self.device)
        self.single_action_space, self.action_space = action_spaces(
            self.agent.dof, self.num_envs, action_space_format
        )

    # ------------------------------------------------------------------------------------------
    # Simulation and cameras
    # ------------------------------------------------------------------------------------------
    @property
    def _default_sim_config(self):
        return SimConfig(
            sim_freq=100,
            control_freq=20,
            gpu_memory_config=GPUMemoryConfig(
                max_rigid_contact_count=2**21,
                max_rigid_patch_count=2**19,
                found_lost_pairs_capacity=2**25,
            ),
        )

    @property
    def _default_sensor_configs(self):
        pose = sapien_utils.look_at(eye=[0.35, 0, 0.55], target=[-0.165, 0, 0.0])
        return [CameraConfig("base_camera", pose, 128, 128, np.pi / 2, 0.01, 100)]

    @property
    def _default_human_render_camera_configs(self):
        pose = sapien_utils.look_at(eye=[0.3, 0.55, 0.5], target=[-0.2, 0.0, 0.05])
        return CameraConfig("render_camera", pose, 512, 512, 1.0, 0.01, 100)

    # ------------------------------------------------------------------------------------------
    # Loading
    # ------------------------------------------------------------------------------------------
    def _load_agent(self, options: dict):
        super()._load_agent(options, sapien.Pose(p=list(self.task_cfg.base_pose)))

    def _load_scene(self, options: dict):
        self.table_scene = TableSceneBuilder(self, robot_init_qpos_noise=self.robot_init_qpos_noise)
        self.table_scene.build()
        self.pool = ObjectPool(
            self, self.object_specs, self.pool_size, self.num_distractors + 1, floor_z=-TABLE_HEIGHT
        )
        self.pool.build(self._batched_episode_rng)
        self.goal_site = self._build_goal_site()
        if self.goal_site is not None:
            self._hidden_objects.append(self.goal_site)
        mode = self._suction_mode or ("kinematic" if self.gpu_sim_enabled else "drive")
        self.suction = SuctionCup(self, self.agent, self.pool, mode)
        self.contacts = ContactMonitor(
            self,
            self.agent.robot,
            self.agent.base_link_names,
            (self.agent.cup_link_name, self.agent.tip_link_name),
            [self.table_scene.table, self.table_scene.ground],
            self.pool,
        )
        self._init_task_buffers()

    def _build_goal_site(self):
        """The visual-only goal marker of ``goal_marker``, or None."""
        marker = self.goal_marker
        if marker is None:
            return None
        if marker.shape == "sphere":
            return actors.build_sphere(
                self.scene,
                radius=marker.radius,
                color=list(marker.color),
                name="goal_site",
                body_type="kinematic",
                add_collision=False,
                initial_pose=sapien.Pose(p=[0, 0, 0.3]),
            )
        # A flat disc: SAPIEN cylinders run along x, so the visual is turned upright locally
        # (the site's own pose is then set with an identity rotation).
        builder = self.scene.create_actor_builder()
        builder.add_cylinder_visual(
            sapien.Pose(q=[0.7071068, 0, 0.7071068, 0]),
            radius=marker.radius,
            half_length=0.001,
            material=sapien.render.RenderMaterial(base_color=[*marker.color[:3], 0.8]),
        )
        builder.initial_pose = sapien.Pose(p=[0, 0, 0.001])
        return builder.build_kinematic(name="goal_site")

    # ------------------------------------------------------------------------------------------
    # What TaskCore reads and sets
    # ------------------------------------------------------------------------------------------
    def _tip_pose(self) -> torch.Tensor:
        return self.agent.tip_raw_pose()

    def _qpos(self) -> torch.Tensor:
        return self.agent.robot.get_qpos()

    def _joint_limits(self) -> torch.Tensor:
        return self.agent.robot.get_qlimits()[0]

    def _joint_target(self) -> torch.Tensor:
        return self.agent.controller._target_qpos

    def _tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        if getattr(self, "_pinocchio", None) is None:
            self._pinocchio = self.agent.robot._objs[0].create_pinocchio_model()
            names = [link.name for link in self.agent.robot.get_links()]
            self._tip_link_index = names.index(self.agent.tip_link_name)
        self._pinocchio.compute_full_jacobian(q)
        return self._pinocchio.get_link_jacobian(self._tip_link_index, local=False)

    def _reset_arm(self, env_idx: torch.Tensor, qpos: torch.Tensor) -> None:
        self.agent.reset(qpos)
        self.agent.robot.set_pose(sapien.Pose(p=list(self.task_cfg.base_pose)))

    def _show_goal(self, env_idx: torch.Tensor) -> None:
        if self.goal_site is not None:
            self.goal_site.set_pose(
                Pose.create_from_pq(self._marker_position(self.goal_pos[env_idx]))
            )

    # ------------------------------------------------------------------------------------------
    # Episode initialization and stepping
    # ------------------------------------------------------------------------------------------
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        self._draw_episode(env_idx, self._batched_episode_rng)

    RESET_OPTIONS: ClassVar[tuple[str, ...]] = ("env_idx", "reconfigure", "reset_to_env_states")

    def _check_reset_args(self, seed, options) -> None:
        """Refuse a bad seed or option before anything is reset (ManiSkill accepts them silently
        or fails deep inside numpy)."""
        self._check_seed(seed)
        if options is None:
            return
        if not isinstance(options, dict):
            raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
        unknown = sorted(set(options) - set(self.RESET_OPTIONS))
        if unknown:
            raise ValueError(
                f"Unknown reset option(s) {unknown}; allowed: {list(self.RESET_OPTIONS)}"
            )
        if "env_idx" in options:
            idx = torch.as_tensor(options["env_idx"]).flatten()
            if idx.numel() == 0 or idx.min() < 0 or idx.max() >= self.num_envs:
                raise ValueError(f"reset env_idx {idx.tolist()} out of range [0, {self.num_envs})")

    def reset(self, seed=None, options=None):
        self._check_reset_args(seed, options)
        if seed is not None and not isinstance(seed, (list, tuple, np.ndarray)):
            # gymnasium's own RNG, which ManiSkill leaves unseeded (its checker asks for it);
            # the task draws from ManiSkill's batched episode RNG, seeded below.
            gym.Env.reset(self, seed=int(seed))
        obs, info = super().reset(seed=seed, options=options)
        env_idx = (options or {}).get("env_idx")
        if env_idx is None:
            self._prev_potential[:] = self._next_potential
        else:
            env_idx = torch.as_tensor(env_idx, device=self.device).long()
            self._prev_potential[env_idx] = self._next_potential[env_idx]
        return obs, info

    def step(self, action):
        parsed = parse_action(action, self.agent.dof, self.num_envs, self.device)
        self.suction.apply(parsed.suction_on, parsed.suction_command, self.pool.chosen)
        self._current_action = torch.cat([parsed.joint_vel, parsed.suction_command[:, None]], dim=1)
        obs, reward, terminated, truncated, info = super().step(parsed.joint_vel)
        self._prev_potential = self._next_potential.clone()
        return obs, reward, terminated, truncated, info

    def _step_action(self, action):
        # After the physics (and, on the GPU, the fetch of its results), before evaluate():
        # the histories take this step's joint positions and action.
        action = super()._step_action(action)
        self._qpos_history = torch.cat(
            [self._qpos_history[:, 1:], self.agent.robot.get_qpos()[:, None]], dim=1
        )
        self._action_history = torch.cat(
            [self._action_history[:, 1:], self._current_action[:, None]], dim=1
        )
        return action

    def _after_simulation_step(self):
        self.suction.after_substep()
