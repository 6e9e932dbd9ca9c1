"""What a task is, whatever simulates it: scene drawing, failure, success, reward, observation.

:class:`TaskCore` holds everything the SAPIEN tasks (``base.py``) and their PyBullet twins
(``maniskill_hybrid.bullet``) share, so both compute the same rules with the same code. A
backend provides the measurements (``_tip_pose``, ``_qpos``, ``_joint_limits``,
``_joint_target``, ``_reset_arm``, ``_show_goal``), an object pool with the
:class:`~maniskill_hybrid.objects.pool.ObjectPool` interface, a suction cup with the
:class:`~maniskill_hybrid.robots.suction.SuctionCup` interface, a contact monitor and an
``elapsed_steps`` tensor; each task file fills the hooks for what differs between tasks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
import torch

from .. import rewards
from ..geometry import quat_to_matrix
from ..objects.catalog import load_catalog
from ..objects.pool import take
from ..robots import DEFAULT_ROBOT, ROBOTS, resolve_robot
from ..spaces import ACTION_FORMATS
from .configs import ROBOT_TASK_CONFIGS, RobotTaskConfig
from .expert_plan import ExpertPlan
from .step_state import StepState

FAIL_REASONS = (
    "none",
    "arm_table_contact",
    "self_collision",
    "joint_limit",
    "object_out_of_workspace",
)
"""``info["fail_reason"]`` is an index into this tuple (0 = not failed)."""
CONTACT_NAMES = ("arm_table", "cup_table", "self_collision", "arm_object")
"""The contact kinds (``contacts.ContactFlags``) that the ``collision`` penalty may count."""
TABLE_HEIGHT = 0.9196429
"""ManiSkill's table top is z = 0; the floor lies this far below."""
MAX_DISTRACTORS = 6
"""More objects than the target and six others do not fit the spawn region without overlap."""
HISTORY = 3
"""Joint positions j_{t-2:t} and the last three actions in the observation."""


@dataclass(frozen=True)
class GoalMarker:
    """The goal's look (visual only): a translucent sphere, or a flat disc on the table."""

    shape: Literal["sphere", "disc"]
    radius: float
    color: tuple[float, float, float, float] = (0.1, 0.9, 0.2, 0.6)


class TaskCore:
    """The simulator-independent half of every task; mixed in before a backend's env class."""

    registered_time_limit: ClassVar[int] = 100
    """The registered ``max_episode_steps`` of every task."""
    expert_plan: ClassVar[ExpertPlan] = ExpertPlan()
    """How the scripted expert solves the task (``maniskill_hybrid.expert``)."""
    goal_marker: ClassVar[GoalMarker | None] = None
    """How the goal is drawn (None: no marker, as in Reach)."""
    joint_limit_margin: ClassVar[float] = 0.02
    """rad: a joint closer than this to a limit has left its allowable range (a failure)."""
    cup_table_contact_fails: ClassVar[bool] = False
    """The suction cup touching the table ends the episode (True) or is only penalised (False,
    the default: with the scripted expert plus joint-velocity noise, every termination on the
    table was the cup's, pressing beside a flat object; benchmarks/noisy_expert.py)."""
    goal_clearance: ClassVar[float] = 0.12
    """m: goals on the table are drawn at least this far from the target's start."""
    fail_reasons: ClassVar[tuple[str, ...]] = FAIL_REASONS
    """The names ``info["fail_reason"]`` indexes (what learners report episodes ended by)."""
    stage_approach_distance: ClassVar[float] = 0.02
    """m: the tip counts as having approached the target within this distance of its surface."""
    stage_carry_distance: ClassVar[float] = 0.03
    """m: a held target counts as carried once its centre has moved this far from its start."""
    stage_goal_distance: ClassVar[float] = 0.05
    """m: a held target counts as near the goal within this distance of it."""
    _goal_keep_out: ClassVar[bool] = True
    """Distractors keep clear of the goal (not for Reach, whose goal is the target itself)."""

    # ------------------------------------------------------------------------------------------
    # Arguments, checked before any scene is built
    # ------------------------------------------------------------------------------------------
    def _configure(
        self,
        robot_uids: str = DEFAULT_ROBOT,
        object_split: str = "train",
        num_distractors: int = 3,
        pool_size: int | None = None,
        robot_init_qpos_noise: float = 0.02,
        suction_mode: str | None = None,
        suction_modes: tuple[str, ...] = (),
        reward_weights: rewards.RewardWeights | dict | None = None,
        action_space_format: str = "dict",
        time_limit: int | None = None,
        failure_keeps_shaping: bool = False,
        reward_form: str = "progress",
        velocity_form: str = "toward_goal",
        terminate_on: Sequence[str] | None = None,
        collision_contacts: Sequence[str] | None = None,
    ) -> str:
        """Check and store the task's arguments; returns the robot's registered uid."""
        if not isinstance(robot_uids, str):
            raise ValueError(f"robot_uids must be one robot name, got {robot_uids!r}")
        uid = resolve_robot(robot_uids)
        self.robot_short_name = next(k for k, v in ROBOTS.items() if v.uid == uid)
        self.object_specs = load_catalog(object_split)
        self.object_split = object_split
        if (
            isinstance(num_distractors, bool)
            or not isinstance(num_distractors, int)
            or not 0 <= num_distractors <= MAX_DISTRACTORS
        ):
            raise ValueError(
                f"num_distractors must be an int in [0, {MAX_DISTRACTORS}], got {num_distractors!r}"
            )
        self.num_distractors = num_distractors
        if pool_size is not None and (
            isinstance(pool_size, bool) or not isinstance(pool_size, int)
        ):
            raise ValueError(
                f"pool_size must be an int or None (the whole split), got {pool_size!r}"
            )
        self.pool_size = len(self.object_specs) if pool_size is None else pool_size
        if not num_distractors + 1 <= self.pool_size <= len(self.object_specs):
            raise ValueError(
                f"pool_size ({self.pool_size}) must lie in [num_distractors + 1, objects in the "
                f"{object_split!r} split] = [{num_distractors + 1}, {len(self.object_specs)}]"
            )
        if suction_mode is not None and suction_mode not in suction_modes:
            raise ValueError(f"Unknown suction_mode {suction_mode!r}; allowed: {suction_modes}")
        self._suction_mode = suction_mode
        if action_space_format not in ACTION_FORMATS:
            raise ValueError(
                f"Unknown action_space_format {action_space_format!r}; allowed: {ACTION_FORMATS}"
            )
        self.action_space_format = action_space_format
        if reward_form not in rewards.REWARD_FORMS:
            raise ValueError(
                f"Unknown reward_form {reward_form!r}; allowed: {rewards.REWARD_FORMS}"
            )
        self.reward_form = reward_form
        """``progress``: stage rewards are potential differences; ``level``: the potentials,
        every step (``maniskill_hybrid.rewards``)."""
        if velocity_form not in rewards.VELOCITY_FORMS:
            raise ValueError(
                f"Unknown velocity_form {velocity_form!r}; allowed: {rewards.VELOCITY_FORMS}"
            )
        self.velocity_form = velocity_form
        """What the ``velocity`` term pays (``rewards.VELOCITY_FORMS``)."""
        if reward_weights is None and reward_form == "level":
            reward_weights = rewards.level_weights()
        self.reward_weights = rewards.RewardWeights.from_any(reward_weights)
        if time_limit is not None and (
            isinstance(time_limit, bool) or not isinstance(time_limit, int) or time_limit < 1
        ):
            raise ValueError(f"time_limit must be a positive int or None, got {time_limit!r}")
        self.time_limit = time_limit if time_limit is not None else self.registered_time_limit
        """The step the time-out penalty falls on. ``gym.make(..., max_episode_steps=N)`` sets
        only the truncating wrapper: pass ``time_limit=N`` too (``hybrid_agents`` does)."""
        self._signed_weights = rewards.signed_weights(
            self.reward_weights, reward_form, self.time_limit
        )
        if (
            isinstance(robot_init_qpos_noise, bool)
            or not isinstance(robot_init_qpos_noise, (int, float))
            or not 0 <= robot_init_qpos_noise <= 0.5
        ):
            raise ValueError(
                f"robot_init_qpos_noise must be a number in [0, 0.5] rad, got {robot_init_qpos_noise!r}"
            )
        self.robot_init_qpos_noise = float(robot_init_qpos_noise)
        if not isinstance(failure_keeps_shaping, bool):
            raise ValueError(
                f"failure_keeps_shaping must be True or False, got {failure_keeps_shaping!r}"
            )
        self.failure_keeps_shaping = failure_keeps_shaping
        """False (the default): a failure's potential is zero, so a crash gives back the stage
        shaping gathered. True: a failure keeps it and costs only its penalties, so coming close
        to the target before a crash is not worse than hovering away from it."""
        self.terminate_on = self._check_terminate_on(terminate_on)
        """The failures that end an episode (``FAIL_REASONS`` names); a contact left out is
        only penalised (``collision``), an object out of the workspace by ``workspace``, and a
        joint limit by nothing. Default: all of them, as in the paper."""
        self._terminating = [name in self.terminate_on for name in FAIL_REASONS[1:]]
        self.collision_contacts = self._check_names(
            "collision_contacts", collision_contacts, CONTACT_NAMES, "contact kinds"
        )
        """The contacts the ``collision`` penalty counts (``CONTACT_NAMES``). Default: all of
        them. Leaving out ``cup_table`` stops charging the cup for touching the table, which a
        noisy approach to a flat target does (the compliant cup, not a rigid link)."""
        self.task_cfg: RobotTaskConfig = ROBOT_TASK_CONFIGS[uid]
        return uid

    # ------------------------------------------------------------------------------------------
    # What a backend provides
    # ------------------------------------------------------------------------------------------
    def _tip_pose(self) -> torch.Tensor:
        """[N, 7] suction tip pose (p, wxyz)."""
        raise NotImplementedError

    def _qpos(self) -> torch.Tensor:
        """[N, dof] joint positions."""
        raise NotImplementedError

    def _joint_limits(self) -> torch.Tensor:
        """[dof, 2] lower and upper joint limits."""
        raise NotImplementedError

    def _joint_target(self) -> torch.Tensor:
        """[N, dof] the joint-velocity controller's integrated target."""
        raise NotImplementedError

    def _tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """[6, dof] the tip's world-frame Jacobian at ``q`` (linear rows first): the expert's."""
        raise NotImplementedError

    def _reset_arm(self, env_idx: torch.Tensor, qpos: torch.Tensor) -> None:
        """Put the arm at ``qpos`` (its controller target too), at rest."""
        raise NotImplementedError

    def _show_goal(self, env_idx: torch.Tensor) -> None:
        """Move the goal marker (if any) to the goal of the envs ``env_idx``."""

    # ------------------------------------------------------------------------------------------
    # Buffers and the episode's draw
    # ------------------------------------------------------------------------------------------
    def target_categories(self) -> list[str]:
        """The category of this episode's target object, per parallel env."""
        ids = self._target_category_ids[
            torch.arange(self.num_envs, device=self.device), self.pool.chosen[:, 0]
        ]
        return [self.category_names[i] for i in ids.tolist()]

    def _init_task_buffers(self) -> None:
        n, dof, dev = self.num_envs, len(self.arm_class.arm_joint_names), self.device
        self.goal_pos = torch.zeros((n, 3), device=dev)
        self.initial_up = torch.zeros((n, 3), device=dev)
        self.initial_up[:, 2] = 1
        self.initial_obj_pos = torch.zeros((n, 3), device=dev)
        # Both histories end with the newest entry, so that an observation is a pure function
        # of the env's state (``get_obs()`` after ``step()`` returns what ``step`` returned).
        self._qpos_history = torch.zeros((n, HISTORY, dof), device=dev)
        self._action_history = torch.zeros((n, HISTORY, dof + 1), device=dev)
        self._current_action = torch.zeros((n, dof + 1), device=dev)
        self._prev_potential = torch.zeros((n, 2), device=dev)
        self._next_potential = torch.zeros((n, 2), device=dev)
        cfg = self.task_cfg
        self._ws_low = torch.tensor(cfg.workspace_low, device=dev)
        self._ws_high = torch.tensor(cfg.workspace_high, device=dev)
        self.category_names = sorted({spec.category for spec in self.object_specs})
        """Every category of the split; ``info["target_category"]`` indexes this list."""
        ids = [
            [
                self.category_names.index(self.pool.spec_of(i, k).category)
                for k in range(self.pool.pool_size)
            ]
            for i in range(n)
        ]
        self._target_category_ids = torch.tensor(ids, dtype=torch.long, device=dev)
        limits = self._joint_limits().to(dev)
        self._q_low = limits[:, 0] + self.joint_limit_margin
        self._q_high = limits[:, 1] - self.joint_limit_margin

    def _draw_episode(self, env_idx: torch.Tensor, rng) -> None:
        """Deal, place and randomize the objects, the goal and the arm's start for ``env_idx``,
        from ``rng`` (one numpy RandomState per env, seeded by the reset)."""
        with torch.device(self.device):
            b = len(env_idx)
            idx = env_idx.cpu().numpy()
            # Let go of anything held before the objects move (a PyBullet constraint refers to
            # a body that the new deal removes).
            self.suction.reset(env_idx)
            # The scene is drawn before the arm's joint noise, so that one seed gives the same
            # objects and goal on every arm (6 and 7 DoF draw different amounts of noise).
            chosen = self.pool.deal(env_idx, rng)
            half = self.pool.half_extents[env_idx[:, None], chosen]  # [b, A, 3]
            radius = self.pool.footprint_radius[env_idx[:, None], chosen].cpu().numpy()
            xy = np.zeros((b, self.pool.num_active, 2), np.float32)
            goals = np.zeros((b, 3), np.float32)
            for j, i in enumerate(idx):
                xy[j], goals[j] = self._sample_layout(rng[i], radius[j], half[j].cpu().numpy())
            yaw = torch.as_tensor(
                np.stack([rng[i].uniform(-np.pi, np.pi, self.pool.num_active) for i in idx])
            )
            self.pool.place(env_idx, torch.as_tensor(xy), yaw.float())
            self.pool.randomize_physics(env_idx, rng)

            home = np.asarray(self.arm_class.home_qpos, dtype=np.float32)
            noise = np.stack(
                [rng[i].normal(0, self.robot_init_qpos_noise, home.shape) for i in idx]
            )
            qpos = torch.as_tensor(home + noise, dtype=torch.float32)
            self._reset_arm(env_idx, qpos)

            self.goal_pos[env_idx] = torch.as_tensor(goals)
            self._show_goal(env_idx)
            target_half_z = half[:, 0, 2]
            self.initial_obj_pos[env_idx] = torch.cat(
                [torch.as_tensor(xy[:, 0]), target_half_z[:, None]], dim=1
            )
            self.initial_up[env_idx] = torch.tensor([0.0, 0.0, 1.0])
            self._qpos_history[env_idx] = qpos[:, None, :].expand(b, HISTORY, -1)
            self._action_history[env_idx] = 0
            self._current_action[env_idx] = 0

    def _sample_layout(self, rng: np.random.RandomState, radius: np.ndarray, half: np.ndarray):
        """Target, goal and distractor positions for one env (numpy, that env's own RNG).

        Distractors are placed by rejection so that no two footprints overlap and none covers
        the goal; one that finds no free spot within 200 tries stays at its last try (it may
        then touch a neighbour; with the default counts the region has ample room).
        """
        center = np.asarray(self.task_cfg.spawn_center)
        extent = np.asarray(self.task_cfg.spawn_half_size)
        target = center + rng.uniform(-extent, extent)
        goal = self._sample_goal(rng, target, half[0])
        placed = [(target, radius[0])]
        keep_out = [(goal[:2], 0.05)] if self._goal_keep_out else []
        xy = [target]
        for a in range(1, len(radius)):
            for _ in range(200):
                cand = center + rng.uniform(-extent - 0.05, extent + 0.05)
                clear = all(np.linalg.norm(cand - p) > r + radius[a] + 0.02 for p, r in placed)
                clear &= all(np.linalg.norm(cand - p) > r + radius[a] for p, r in keep_out)
                if clear:
                    break
            placed.append((cand, radius[a]))
            xy.append(cand)
        return np.stack(xy), goal

    def _sample_goal(
        self, rng: np.random.RandomState, target_xy: np.ndarray, target_half: np.ndarray
    ) -> np.ndarray:
        """The goal position for an episode; tasks override."""
        raise NotImplementedError

    def _sample_table_goal(self, rng, target_xy, target_half) -> np.ndarray:
        """A goal on the table, in the spawn region, at least ``goal_clearance`` from the target."""
        center = np.asarray(self.task_cfg.spawn_center)
        extent = np.asarray(self.task_cfg.spawn_half_size)
        for _ in range(200):
            xy = center + rng.uniform(-extent, extent)
            if np.linalg.norm(xy - target_xy) >= self.goal_clearance:
                break
        return np.array([xy[0], xy[1], target_half[2]], np.float32)

    def _marker_position(self, goal: torch.Tensor) -> torch.Tensor:
        """Where the goal marker is drawn for a goal position (a disc lies on the table)."""
        if self.goal_marker is not None and self.goal_marker.shape == "disc":
            marker = goal.clone()
            marker[:, 2] = 0.001
            return marker
        return goal

    @staticmethod
    def _check_terminate_on(names: Sequence[str] | None) -> tuple[str, ...]:
        return TaskCore._check_names("terminate_on", names, FAIL_REASONS[1:], "failure names")

    @staticmethod
    def _check_names(
        kwarg: str, names: Sequence[str] | None, allowed: tuple[str, ...], what: str
    ) -> tuple[str, ...]:
        """A subset of ``allowed`` in its order (None: all of it); anything else is refused."""
        if names is None:
            return allowed
        if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names):
            raise ValueError(f"{kwarg} must be a list of {what}, got {names!r}")
        unknown = sorted(set(names) - set(allowed))
        if unknown:
            raise ValueError(f"Unknown {kwarg} name(s) {unknown}; allowed: {list(allowed)}")
        return tuple(n for n in allowed if n in names)

    @staticmethod
    def _check_seed(seed) -> None:
        """Refuse a bad reset seed before anything is reset."""
        seeds = (
            seed if isinstance(seed, (list, tuple, np.ndarray)) else [] if seed is None else [seed]
        )
        for value in seeds:
            if (
                isinstance(value, (bool, np.bool_))
                or not isinstance(value, (int, np.integer))
                or not 0 <= value < 2**32
            ):
                raise ValueError(f"reset seed must be an int in [0, 2**32), got {value!r}")

    # ------------------------------------------------------------------------------------------
    # Evaluation: success, failure and every reward term
    # ------------------------------------------------------------------------------------------
    def evaluate(self) -> dict[str, Any]:
        n = self.num_envs
        tip = self._tip_pose()
        target = self.pool.chosen[:, 0].clone()  # info must not share memory with the env
        obj = self.pool.raw_pose_of(target)
        obj_vel = self.pool.velocity_of(target)
        rotations = quat_to_matrix(torch.cat([tip[:, 3:], obj[:, 3:]]))  # one call for both
        axis, obj_rot = rotations[:n, :, 2], rotations[n:]
        points = self.pool.surface_of(target, obj, rotation=obj_rot)
        gaps = points - tip[:, None, :3]
        gap_norms = torch.linalg.norm(gaps, dim=-1)
        nearest = gap_norms.argmin(dim=1, keepdim=True)
        tip_to_surface = gaps.gather(1, nearest[..., None].expand(-1, 1, 3))[:, 0]
        tip_to_object_dist = gap_norms.gather(1, nearest)[:, 0]
        is_grasped = self.suction.held == target
        object_to_goal = self.goal_pos - obj[:, :3]
        object_to_goal_dist = torch.linalg.norm(object_to_goal, dim=-1)
        up = obj_rot[:, :, 2]

        # PhysX's contact list still describes the scene before a reset until the next physics
        # step: an env that has not stepped since its reset has made no contact yet.
        contacts = self.contacts.read(self.suction.held, target, stale=self.elapsed_steps == 0)
        qpos = self._qpos()
        joint_limit = ((qpos < self._q_low) | (qpos > self._q_high)).any(dim=1)
        object_out = ((obj[:, :3] < self._ws_low) | (obj[:, :3] > self._ws_high)).any(dim=1)
        tip_out = ((tip[:, :3] < self._ws_low) | (tip[:, :3] > self._ws_high)).any(dim=1)
        fail_flags = torch.stack(
            [
                contacts.arm_table | (contacts.cup_table & self.cup_table_contact_fails),
                contacts.self_collision,
                joint_limit,
                object_out,
            ],
            dim=1,
        )
        if not all(self._terminating):  # the default (all terminate) skips the mask
            fail_flags &= fail_flags.new_tensor(self._terminating)
        fail = fail_flags.any(dim=1)
        # The first failure in FAIL_REASONS order (argmax returns the first maximum).
        fail_reason = torch.where(fail, fail_flags.int().argmax(dim=1) + 1, 0)

        state = StepState(
            tip=tip,
            axis=axis,
            obj=obj,
            obj_vel=obj_vel,
            up=up,
            target=target,
            is_grasped=is_grasped,
            tip_to_surface=tip_to_surface,
            tip_to_object_dist=tip_to_object_dist,
            object_to_goal_dist=object_to_goal_dist,
            initial_obj_pos=self.initial_obj_pos.clone(),
        )
        success = self._success(state) & ~fail
        terminated = success | fail

        phi = self._stage_potentials(state)
        gives_back = fail[:, None] & (not self.failure_keeps_shaping)
        self._next_potential = torch.where(gives_back, torch.zeros_like(phi), phi)
        if self.reward_form == "level":
            stage_reward = self._next_potential
        else:
            stage_reward = self._next_potential - self._prev_potential
        timeout = (self.elapsed_steps >= self.time_limit) & ~terminated
        terms = {
            "approach": stage_reward[:, 0],
            "transport": stage_reward[:, 1],
            "velocity": self._velocity_reward(state, object_to_goal),
            "collision": self._collision(contacts).float(),
            "timeout": timeout.float(),
            "inclination": rewards.inclination(axis),
            "jerk": rewards.jerk(
                self._action_history[:, -1, :-1], self._action_history[:, -2, :-1]
            ),
            "tilt": rewards.tilt(up, self.initial_up),
            "workspace": (tip_out | object_out).float(),
            "drop": self.suction.let_go.float()
            * rewards.drop_height(obj[:, 2] - take(self.pool.half_extents, target)[:, 2]),
            "throw": self.suction.let_go.float() * rewards.throw_speed(obj_vel),
        }
        info = dict(
            success=success,
            fail=fail,
            fail_reason=fail_reason,
            is_grasped=is_grasped,
            suction_active=self.suction.attached,
            tip_to_object_dist=tip_to_object_dist,
            object_to_goal_dist=object_to_goal_dist,
            arm_table_contact=contacts.arm_table,
            cup_table_contact=contacts.cup_table,
            self_collision=contacts.self_collision,
            arm_object_contact=contacts.arm_object,
            joint_limit=joint_limit,
            object_out_of_workspace=object_out,
            tip_out_of_workspace=tip_out,
        )
        info.update({f"reward_{k}": v for k, v in terms.items()})
        info.update({f"stage_{k}": v for k, v in self._stages(state).items()})
        info["target_category"] = self._target_category_ids[
            torch.arange(n, device=self.device), target
        ]
        info.update(state.to_info())
        return info

    def _collision(self, contacts) -> torch.Tensor:
        """[N] bool: a contact of a kind that ``collision_contacts`` counts."""
        hit = torch.zeros_like(contacts.arm_table)
        for name in self.collision_contacts:
            hit = hit | getattr(contacts, name)
        return hit

    @staticmethod
    def _held_at_goal(state: StepState, threshold: float) -> torch.Tensor:
        """Pick's and Move's success: the target is held, its centre within ``threshold``."""
        return state.is_grasped & (state.object_to_goal_dist < threshold)

    def _success(self, state: StepState) -> torch.Tensor:
        raise NotImplementedError

    # -- reward staging: the hooks a task fills --------------------------------------------------
    def _stage_potentials(self, state: StepState) -> torch.Tensor:
        """[N, 2] potentials of the approach and transport stages (``rewards`` module).

        Transport is 0.5 for holding the target (``_holding_credit``) plus 0.5 x the
        target's closeness to the goal once contact has been made (held now, or held and let
        go). The holding half is lost when the target is dropped: with it kept, attaching and
        letting go at once was worth as much as the attach itself, and policies learned to
        drop what they had just attached (docs/benchmarks.md)."""
        contact_made = state.is_grasped | (self.suction.released & (self.suction.held < 0))
        phi = rewards.closeness(
            torch.stack([state.tip_to_object_dist, state.object_to_goal_dist], dim=1)
        )
        transport = (
            0.5 * self._holding_credit(state).float() + 0.5 * contact_made.float() * phi[:, 1]
        )
        return torch.stack([phi[:, 0], transport], dim=1)

    def _holding_credit(self, state: StepState) -> torch.Tensor:
        """[N] bool: where the transport potential's holding half counts. Tasks that end
        with the target held (Pick, Move) credit holding only; Put credits its release in the
        goal region too."""
        return state.is_grasped

    def _velocity_reward(self, state: StepState, object_to_goal: torch.Tensor) -> torch.Tensor:
        """The target's speed toward the goal, over 0.5 m/s, clipped to [-1, 1], while it is
        held; in the ``arrive`` forms capped near the goal, in ``settle_xy`` charged near it,
        and in both counted wherever the holding credit is (Put: after a release in the region
        too, so a throw's slide costs)."""
        if self.velocity_form == "toward_goal":
            goal_dir = object_to_goal / state.object_to_goal_dist.clamp(min=1e-6)[:, None]
            return state.is_grasped.float() * rewards.toward_goal_velocity(state.obj_vel, goal_dir)
        planar = self.velocity_form in ("arrive_xy", "settle_xy")
        offset = object_to_goal[:, :2] if planar else object_to_goal
        velocity = state.obj_vel[:, :2] if planar else state.obj_vel
        distance = torch.linalg.norm(offset, dim=-1)
        goal_dir = offset / distance.clamp(min=1e-6)[:, None]
        shape = (
            rewards.settle_velocity
            if self.velocity_form == "settle_xy"
            else rewards.arrival_velocity
        )
        value = shape(velocity, goal_dir, distance)
        return self._holding_credit(state).float() * value

    def _stages(self, state: StepState) -> dict[str, torch.Tensor]:
        """The task's stage flags of this step, in order (``info["stage_*"]``). An episode's
        funnel is which of them were ever true: it shows where failing episodes stop."""
        held = state.is_grasped
        moved = torch.linalg.norm(state.obj[:, :3] - state.initial_obj_pos, dim=-1)
        return dict(
            approached=state.tip_to_object_dist < self.stage_approach_distance,
            attached=held,
            carried=held & (moved > self.stage_carry_distance),
            near_goal=held & (state.object_to_goal_dist < self.stage_goal_distance),
        )

    # ------------------------------------------------------------------------------------------
    # Observation: the agent's part, then the task's, in this order
    # ------------------------------------------------------------------------------------------
    def _get_obs_agent(self):
        return dict(
            qpos_history=self._qpos_history.flatten(1),
            joint_target=self._joint_target().clone(),
        )

    def _get_obs_extra(self, info: dict):
        state = StepState.from_info(info)
        tip_pos, obj_pos = state.tip[:, :3], state.obj[:, :3]
        return dict(
            tip_pos=tip_pos,
            tip_axis=state.axis,
            tip_to_object=obj_pos - tip_pos,
            tip_to_surface=state.tip_to_surface,
            object_to_goal=self.goal_pos - obj_pos,
            tip_to_goal=self.goal_pos - tip_pos,
            goal_pos=self.goal_pos.clone(),
            object_half_extents=take(self.pool.half_extents, state.target),
            object_up=state.up,
            suction=torch.stack(
                [
                    self.suction.attached.float(),
                    self.suction.released.float(),
                    self.suction.command,
                ],
                dim=1,
            ),
            previous_actions=self._action_history.flatten(1),
        )

    # ------------------------------------------------------------------------------------------
    # Reward
    # ------------------------------------------------------------------------------------------
    def compute_dense_reward(self, obs: Any, action: torch.Tensor, info: dict):
        terms = {k: info[f"reward_{k}"] for k in rewards.STAGE_TERMS + rewards.PENALTY_TERMS}
        return rewards.combine(terms, info["success"], self._signed_weights)

    def compute_normalized_dense_reward(self, obs: Any, action: torch.Tensor, info: dict):
        return self.compute_dense_reward(obs, action, info) / rewards.success_reward(
            self.reward_weights, self.reward_form, self.time_limit
        )

    def compute_sparse_reward(self, obs: Any, action: torch.Tensor, info: dict):
        return info["success"].float()

    def _task_state(self) -> dict[str, torch.Tensor]:
        """The task's own buffers, saved and restored with the sim state."""
        return dict(
            goal_pos=self.goal_pos,
            chosen=self.pool.chosen,
            initial_up=self.initial_up,
            qpos_history=self._qpos_history,
            action_history=self._action_history,
            current_action=self._current_action,
            prev_potential=self._prev_potential,
        )
