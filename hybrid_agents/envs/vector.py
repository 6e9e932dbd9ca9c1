"""Build vector envs and turn their outputs into torch tensors on the training device.

Two backends, one adapter (`HybridVectorEnv`):
- ManiSkill with CUDA: `ManiSkillVectorEnv` over one GPU-simulated batch (physx_cuda);
  tensors stay on the GPU, final observations come as `infos["final_observation"]`.
- Everything else (gymnasium envs, ManiSkill on physx_cpu wrapped in `CPUGymWrapper`):
  gymnasium's `SyncVectorEnv` for one env, `AsyncVectorEnv` (processes) for more, both
  in SAME_STEP autoreset mode so the real final observation is `infos["final_obs"]`.
The adapter hands the loop s' = the true last observation of every transition (also at
truncation, so the bootstrap is not lost) and the per-episode return/length/success.
Observations that are not a flat Box (Dict, Tuple, Discrete parts) are flattened per env
with gymnasium's `flatten`, the layout `observation_dim` counts.
"""

from __future__ import annotations

import difflib
import functools
import importlib
import inspect
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NamedTuple

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector.utils import iterate

from hybrid_agents.envs import toy, toy_sequence
from hybrid_agents.envs.spaces import (
    HybridActionSpec,
    UnsupportedSpaceError,
    flatten_observation,
    observation_dim,
)

Vectorization = Literal["auto", "sync", "async"]
SimBackend = Literal["auto", "physx_cpu", "physx_cuda"]


class UnknownEnvError(ValueError):
    """An env id that is registered nowhere."""


# -- finding and describing envs ------------------------------------------------------------


def split_env_id(env_id: str) -> tuple[str | None, str]:
    """(module, registered id) of gymnasium's ``module:Name-vN`` form; (None, env_id) without
    a module."""
    if ":" not in env_id:
        return None, env_id
    module, _, name = env_id.partition(":")
    if not module or not name or ":" in name:
        raise UnknownEnvError(f"env id {env_id!r} is neither 'Name-vN' nor 'module:Name-vN'")
    return module, name


def _close_ids(name: str) -> str:
    close = difflib.get_close_matches(name, list(gym.registry), n=5, cutoff=0.5)
    return f" Did you mean: {', '.join(close)}?" if close else ""


def ensure_registered(env_id: str) -> str:
    """Make `env_id` known to gymnasium; returns the id it is registered under.

    ``module:Name-vN`` imports `module` first, so a package that registers hybrid-action
    envs on import trains without code here; the config keeps the full string, so resume,
    evaluation and every AsyncVectorEnv worker import it again. A bare id imports
    maniskill_hybrid (our robot tasks) and mani_skill.envs (ManiSkill's own) on demand:
    both register on import and are optional, so the trainer works without them.
    """
    toy.register_toy_envs()
    toy_sequence.register_toy_sequence_env()
    module, name = split_env_id(env_id)
    if module is not None:
        try:
            importlib.import_module(module)
        except Exception as err:  # any failure of a user's module means "cannot import"
            raise UnknownEnvError(
                f"env id {env_id!r}: cannot import module {module!r} ({type(err).__name__}: {err})"
            ) from err
        if name in gym.registry:
            return name
        raise UnknownEnvError(
            f"unknown env id {name!r}: importing {module!r} did not register it with "
            f"gymnasium.{_close_ids(name)}"
        )
    if env_id in gym.registry:
        return env_id
    for optional in ("maniskill_hybrid", "mani_skill.envs"):
        try:
            importlib.import_module(optional)
        except ImportError:
            continue
        if env_id in gym.registry:
            return env_id
    raise UnknownEnvError(
        f"unknown env id {env_id!r}: it is not registered with gymnasium.{_close_ids(env_id)}"
    )


def is_maniskill_env(env_id: str) -> bool:
    """True for envs registered through ManiSkill's `register_env` (batched torch API)."""
    entry_point = gym.spec(ensure_registered(env_id)).entry_point
    func = getattr(entry_point, "func", entry_point)
    return getattr(func, "__module__", "").startswith("mani_skill.")


def env_accepts_kwarg(env_id: str, name: str) -> bool:
    """Whether `gym.make(env_id, **{name: ...})` takes `name` (e.g. `object_split`)."""
    env_id = ensure_registered(env_id)
    spec = gym.spec(env_id)
    if name in (spec.kwargs or {}):
        return True
    if is_maniskill_env(env_id):
        from mani_skill.utils.registration import REGISTERED_ENVS

        targets: list[Any] = list(REGISTERED_ENVS[env_id].cls.__mro__)
    else:
        creator = spec.entry_point
        if isinstance(creator, str):
            creator = gym.envs.registration.load_env_creator(creator)
        targets = list(creator.__mro__) if inspect.isclass(creator) else [creator]
    for target in targets:
        func = target.__init__ if inspect.isclass(target) else target
        try:
            if name in inspect.signature(func).parameters:
                return True
        except (TypeError, ValueError):
            continue
    return False


def build_env_kwargs(
    robot: str | None, object_split: str | None, env_kwargs: str | dict
) -> dict[str, Any]:
    """kwargs for gym.make: the JSON `env_kwargs`, plus robot/object_split only when set."""
    if isinstance(env_kwargs, str):
        try:
            kwargs = json.loads(env_kwargs) if env_kwargs.strip() else {}
        except json.JSONDecodeError as err:
            raise ValueError(f"env_kwargs {env_kwargs!r} is not valid JSON: {err}") from None
    else:
        kwargs = dict(env_kwargs)
    if not isinstance(kwargs, dict):
        raise ValueError(f"env_kwargs must be a JSON object, got {env_kwargs!r}")
    if robot is not None:
        kwargs["robot_uids"] = robot
    if object_split is not None:
        kwargs["object_split"] = object_split
    return kwargs


def scoring_env_kwargs(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The kwargs of an env that scores trials: `env_kwargs` less `terminate_on`.

    A run may train with some failures only penalised (`terminate_on`), but its trials are
    scored as the paper scores them: every failure ends the episode unsuccessfully, so runs
    trained with and without the option are compared by one rule.
    """
    return {key: value for key, value in env_kwargs.items() if key != "terminate_on"}


# -- single envs and videos -----------------------------------------------------------------


MAX_VIDEOS = 10
"""Videos written per recorded env: rendering every trial of a 100-trial evaluation on a CPU
costs more than the trials."""


class VideoRecorder(gym.Wrapper):
    """Writes one mp4 per episode from `render()` frames (needs render_mode="rgb_array")."""

    def __init__(
        self,
        env: gym.Env,
        video_dir: str | Path,
        prefix: str = "episode",
        max_videos: int = MAX_VIDEOS,
        fps: int = 20,
    ) -> None:
        super().__init__(env)
        self.video_dir, self.prefix, self.max_videos, self.fps = (
            Path(video_dir),
            prefix,
            max_videos,
            fps,
        )
        self.frames: list[np.ndarray] = []
        self.episodes = 0

    def _capture(self) -> None:
        if self.episodes < self.max_videos:
            frame = self.env.render()
            if frame is not None:
                self.frames.append(np.asarray(frame)[..., :3].astype(np.uint8))

    def reset(self, **kwargs: Any) -> Any:
        self.frames = []
        out = self.env.reset(**kwargs)
        self._capture()
        return out

    def step(self, action: Any) -> Any:
        out = self.env.step(action)
        self._capture()
        if (out[2] or out[3]) and self.frames:
            import imageio.v2 as imageio

            self.video_dir.mkdir(parents=True, exist_ok=True)
            path = self.video_dir / f"{self.prefix}_{self.episodes:04d}.mp4"
            imageio.mimwrite(path, self.frames, fps=self.fps, macro_block_size=1)
            self.frames = []
            self.episodes += 1
        return out


def _time_limit_kwarg(env_id: str, max_episode_steps: int) -> dict[str, int]:
    """``time_limit=N`` for envs that take it (the robot tasks put their time-out penalty on
    that step); gym.make's ``max_episode_steps`` only sets the wrapper that truncates."""
    return {"time_limit": max_episode_steps} if env_accepts_kwarg(env_id, "time_limit") else {}


def make_single_env(
    env_id: str,
    env_kwargs: dict[str, Any],
    max_episode_steps: int | None = None,
    render_mode: str | None = None,
    video_dir: str | None = None,
    video_prefix: str = "episode",
) -> gym.Env:
    """One unbatched numpy env (ManiSkill ones on physx_cpu inside CPUGymWrapper).

    Module-level so AsyncVectorEnv can pickle it into a spawned process; `env_id` may be
    ``module:Name-vN``, and the worker imports the module here.
    """
    env_id = ensure_registered(env_id)
    kwargs = dict(env_kwargs)
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = max_episode_steps
        kwargs |= _time_limit_kwarg(env_id, max_episode_steps)
    if render_mode is not None:
        kwargs["render_mode"] = render_mode
    if is_maniskill_env(env_id):
        from mani_skill.utils.wrappers.gymnasium import CPUGymWrapper

        kwargs.setdefault("obs_mode", "state")
        if not torch.cuda.is_available():  # render on the CPU (lavapipe) without a warning
            kwargs.setdefault("render_backend", "cpu")
        env = CPUGymWrapper(gym.make(env_id, num_envs=1, sim_backend="physx_cpu", **kwargs))
    else:
        env = gym.make(env_id, **kwargs)
    if video_dir is not None:
        env = VideoRecorder(env, video_dir, prefix=video_prefix)
    return env


# -- the adapter ----------------------------------------------------------------------------


@dataclass
class EpisodeStats:
    """One finished episode."""

    env_index: int
    episode_return: float
    length: int
    success: bool | None  # None when the env reports no "success"
    terminated: bool
    stages: dict[str, bool] = field(default_factory=dict)
    """Which of the env's ``info["stage_*"]`` flags were true at some step (the funnel)."""
    reward_terms: dict[str, float] = field(default_factory=dict)
    """The episode's sum of every ``info["reward_*"]`` term (unweighted, in info units)."""
    category: str | None = None
    """The target object's category, where the env reports ``info["target_category"]``."""
    outcome: str | None = None
    """Why it ended: "success", the env's failure name (``info["fail_reason"]`` indexing its
    ``fail_reasons``), "time_limit" (truncated) or "terminated"; None for envs without
    ``fail_reason``."""
    mode_fractions: tuple[float, ...] = ()
    """The share of the episode's steps that took each discrete mode (index k = mode k): where
    a policy's mode head has settled, e.g. a suction policy that never switches on."""


class VectorStep(NamedTuple):
    """One vector step as torch tensors on the training device."""

    obs: torch.Tensor  # [N, D] to act on next (reset observations where an episode ended)
    next_obs: torch.Tensor  # [N, D] s' of this transition (the real final obs where done)
    reward: torch.Tensor  # [N] float32
    terminated: torch.Tensor  # [N] bool
    truncated: torch.Tensor  # [N] bool
    episodes: list[EpisodeStats]


def _masked(infos: dict, key: str) -> tuple[Any, Any] | None:
    """(values, mask) of an info key in gymnasium's vector-info layout, or None."""
    if key not in infos:
        return None
    return infos[key], infos.get(f"_{key}")


class HybridVectorEnv:
    """Normalises gymnasium and ManiSkill vector envs to one torch interface."""

    def __init__(
        self, env: Any, backend: Literal["gymnasium", "maniskill"], device: torch.device | str
    ) -> None:
        self.env, self.backend, self.device = env, backend, torch.device(device)
        self.num_envs = int(env.num_envs)
        self.single_action_space = env.single_action_space
        self.single_observation_space = env.single_observation_space
        self.spec = HybridActionSpec.from_space(self.single_action_space)
        self.obs_dim = observation_dim(self.single_observation_space)
        self._box_obs = isinstance(self.single_observation_space, spaces.Box)
        if backend == "maniskill" and not self._box_obs:
            raise UnsupportedSpaceError(
                f"unsupported observation space {self.single_observation_space!r}: batched "
                "ManiSkill envs need a Box (obs_mode='state')"
            )
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, dtype=np.int64)
        self._success = np.zeros(self.num_envs, dtype=bool)
        self._has_success = False
        self._stages: dict[str, np.ndarray] = {}
        self._terms: dict[str, np.ndarray] = {}
        self._mode_counts = np.zeros((self.num_envs, self.spec.num_modes), dtype=np.int64)
        self._category_names = _env_list(env, backend, "category_names")
        self._fail_reasons = _env_list(env, backend, "fail_reasons")
        self.last_infos: dict = {}
        """The env's info dict of the last step, as the wrapped env returned it (for probes)."""

    def _tensor(self, x: Any, dtype: torch.dtype = torch.float32) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x) if not torch.is_tensor(x) else x).to(
            self.device, dtype
        )

    def _obs(self, obs: Any) -> torch.Tensor:
        """[N, D]: a Box batch reshaped (ManiSkill's tensors stay on their device), anything
        else flattened env by env exactly as gymnasium's `flatten` does."""
        if self._box_obs:
            return self._tensor(obs).reshape(self.num_envs, -1)
        space = self.single_observation_space
        rows = [flatten_observation(space, o) for o in iterate(self.env.observation_space, obs)]
        return self._tensor(np.stack(rows))

    def reset(self, seed: int | None = None) -> torch.Tensor:
        obs, _ = self.env.reset(seed=seed)
        self._returns[:], self._lengths[:], self._success[:] = 0.0, 0, False
        self._stages, self._terms = {}, {}
        self._mode_counts[:] = 0
        return self._obs(obs)

    def _track_episode_info(self, infos: dict, done: np.ndarray) -> np.ndarray | None:
        """Fold this step's stage flags and reward terms into the running episodes; returns
        the target category id per env (None when the env reports none)."""
        for key in infos:
            if key.startswith("stage_") or key.startswith("reward_"):
                values = self._per_env(infos, key, done)
                if values is None:
                    continue
                if key.startswith("stage_"):
                    acc = self._stages.setdefault(key[6:], np.zeros(self.num_envs, dtype=bool))
                    acc |= values.astype(bool)
                else:
                    acc = self._terms.setdefault(key[7:], np.zeros(self.num_envs))
                    acc += values.astype(np.float64)
        if self._category_names is None or "target_category" not in infos:
            return None
        return self._per_env(infos, "target_category", done)

    def _per_env(self, infos: dict, key: str, done: np.ndarray) -> np.ndarray | None:
        """Per-env values of an info key at this step, taken from final_info where an episode
        ended (the top-level info of those envs already describes the reset); None if absent."""
        if self.backend == "maniskill":
            if key not in infos:
                return None
            values = torch.as_tensor(infos[key]).reshape(self.num_envs).clone()
            final = infos.get("final_info", {})
            if done.any() and key in final:
                mask = torch.as_tensor(done, device=values.device)
                values[mask] = torch.as_tensor(final[key]).reshape(self.num_envs)[mask]
            return values.cpu().numpy()
        current, final = _masked(infos, key), _masked(infos.get("final_info", {}), key)
        if current is None and final is None:
            return None
        out = np.zeros(self.num_envs)
        for part, rows in ((current, np.ones(self.num_envs, dtype=bool)), (final, done)):
            if part is not None:
                values, mask = part
                valid = rows & (np.asarray(mask, dtype=bool) if mask is not None else True)
                values = np.asarray(values, dtype=np.float64).reshape(self.num_envs)
                out = np.where(valid, values, out)
        return out

    def info_flag(self, key: str) -> torch.Tensor:
        """bool [N]: an info flag of the last step as the envs now stand (an env that just reset
        reports its new episode's first state)."""
        values = self._per_env(self.last_infos, key, np.zeros(self.num_envs, dtype=bool))
        if values is None:
            flags = sorted(k for k in self.last_infos if not k.startswith("_"))
            raise KeyError(f"the env reports no info {key!r}; it reports: {', '.join(flags)}")
        return torch.as_tensor(values.astype(bool), device=self.device)

    def step(self, a_d: torch.Tensor, a_c: torch.Tensor) -> VectorStep:
        action = self.spec.to_env(a_d, a_c, as_numpy=self.backend == "gymnasium")
        obs, reward, terminated, truncated, infos = self.env.step(action)
        self.last_infos = infos
        obs_t = self._obs(obs)
        reward_t = self._tensor(reward).reshape(self.num_envs)
        term = self._tensor(terminated, torch.bool).reshape(self.num_envs)
        trunc = self._tensor(truncated, torch.bool).reshape(self.num_envs)
        done = (term | trunc).cpu().numpy()
        next_obs = obs_t.clone()
        success = self._step_success(infos, done)
        if done.any():
            next_obs[torch.as_tensor(done, device=self.device)] = self._final_obs(infos, done)

        self._returns += reward_t.double().cpu().numpy()
        self._lengths += 1
        modes = a_d.reshape(self.num_envs).cpu().numpy()
        self._mode_counts[np.arange(self.num_envs), modes] += 1
        category = self._track_episode_info(infos, done)
        fail_reason = (
            self._per_env(infos, "fail_reason", done) if self._fail_reasons is not None else None
        )
        if success is not None:
            self._has_success = True
            self._success |= success
        episodes = []
        term_np = term.cpu().numpy()
        for i in np.flatnonzero(done):
            episodes.append(
                EpisodeStats(
                    int(i),
                    float(self._returns[i]),
                    int(self._lengths[i]),
                    bool(self._success[i]) if self._has_success else None,
                    bool(term_np[i]),
                    {k: bool(v[i]) for k, v in self._stages.items()},
                    {k: float(v[i]) for k, v in self._terms.items()},
                    self._category_names[int(category[i])] if category is not None else None,
                    self._outcome(i, term_np[i], fail_reason),
                    tuple((self._mode_counts[i] / self._lengths[i]).tolist()),
                )
            )
            self._returns[i], self._lengths[i], self._success[i] = 0.0, 0, False
            self._mode_counts[i] = 0
            for acc in (*self._stages.values(), *self._terms.values()):
                acc[i] = 0
        return VectorStep(obs_t, next_obs, reward_t, term, trunc, episodes)

    def _outcome(self, i: int, terminated: bool, fail_reason: np.ndarray | None) -> str | None:
        if fail_reason is None or self._fail_reasons is None:
            return None
        if self._has_success and self._success[i]:
            return "success"
        if not terminated:
            return "time_limit"
        reason = int(fail_reason[i])
        return self._fail_reasons[reason] if 0 < reason < len(self._fail_reasons) else "terminated"

    def _final_obs(self, infos: dict, done: np.ndarray) -> torch.Tensor:
        """The observations the finished episodes really ended in: [num_done, D]."""
        if self.backend == "maniskill":
            final = infos["final_observation"]
            return self._tensor(final).reshape(self.num_envs, -1)[
                torch.as_tensor(done, device=self.device)
            ]
        # An object array of each env's own (unbatched) observation, None where not done.
        final, space = infos["final_obs"], self.single_observation_space
        return self._tensor(
            np.stack([flatten_observation(space, final[i]) for i in np.flatnonzero(done)])
        )

    def _step_success(self, infos: dict, done: np.ndarray) -> np.ndarray | None:
        """Per-env success flag of this step (taken from final_info where an episode ended)."""
        success = self._per_env(infos, "success", done)
        return None if success is None else success.astype(bool)

    def close(self) -> None:
        self.env.close()


def _env_list(env: Any, backend: str, name: str) -> list[str] | None:
    """A list attribute of the env that an info key indexes (``category_names`` for
    ``info["target_category"]``, ``fail_reasons`` for ``info["fail_reason"]``), or None."""
    if backend == "maniskill":
        names = getattr(env.unwrapped, name, None)
        return list(names) if names is not None else None
    # Asked first: a missing attribute would shut an async worker down.
    if not all(env.call("has_wrapper_attr", name)):
        return None
    return list(env.get_attr(name)[0])


def make_vector_env(
    env_id: str,
    num_envs: int,
    env_kwargs: dict[str, Any],
    device: torch.device | str = "cpu",
    sim_backend: SimBackend = "auto",
    vectorization: Vectorization = "auto",
    max_episode_steps: int | None = None,
    render_mode: str | None = None,
    video_dir: str | None = None,
) -> HybridVectorEnv:
    """The vector env for `env_id` (``Name-vN`` or ``module:Name-vN``); raises
    UnknownEnvError / UnsupportedSpaceError early."""
    registered_id = ensure_registered(env_id)
    device = torch.device(device)
    maniskill = is_maniskill_env(registered_id)
    if sim_backend == "auto":
        sim_backend = "physx_cuda" if maniskill and device.type == "cuda" else "physx_cpu"
    # One CPU env needs no gymnasium vector env: ManiSkill's own wrapper keeps everything in
    # torch, skipping the numpy round trip of CPUGymWrapper and gymnasium's per-key info
    # batching (~1 ms a step, a tenth of a training step here).
    single_cpu = sim_backend == "physx_cpu" and num_envs == 1 and vectorization == "auto"
    if maniskill and (sim_backend == "physx_cuda" or single_cpu):
        from mani_skill.vector.wrappers.gymnasium import ManiSkillVectorEnv

        kwargs = {"obs_mode": "state", **env_kwargs}
        if max_episode_steps is not None:
            kwargs["max_episode_steps"] = max_episode_steps
            kwargs |= _time_limit_kwarg(registered_id, max_episode_steps)
        if render_mode is not None:
            kwargs["render_mode"] = render_mode
        if not torch.cuda.is_available():
            kwargs.setdefault("render_backend", "cpu")
        env = gym.make(registered_id, num_envs=num_envs, sim_backend=sim_backend, **kwargs)
        if video_dir is not None:
            from mani_skill.utils.gym_utils import find_max_episode_steps_value
            from mani_skill.utils.wrappers import RecordEpisode

            recorder = RecordEpisode(
                env,
                output_dir=video_dir,
                save_trajectory=False,
                max_steps_per_video=find_max_episode_steps_value(env),
            )
            # MAX_VIDEOS here too; `_video_id` is the index of the last video RecordEpisode
            # wrote (-1 before the first).
            recorder.save_video_trigger = lambda _steps: (
                getattr(recorder, "_video_id", -1) + 1 < MAX_VIDEOS
            )
            env = recorder
        vector = ManiSkillVectorEnv(env, num_envs, ignore_terminations=False, record_metrics=False)
        return HybridVectorEnv(vector, "maniskill", device)

    def factory(i: int) -> functools.partial:
        prefix = f"env{i}_episode"
        return functools.partial(
            make_single_env, env_id, env_kwargs, max_episode_steps, render_mode, video_dir, prefix
        )

    fns = [factory(i) for i in range(num_envs)]
    mode = gym.vector.AutoresetMode.SAME_STEP
    use_async = vectorization == "async" or (vectorization == "auto" and num_envs > 1)
    if use_async:
        # spawn, not fork: simulators (SAPIEN, Vulkan) and torch threads do not survive a fork.
        env = gym.vector.AsyncVectorEnv(fns, context="spawn", autoreset_mode=mode)
    else:
        env = gym.vector.SyncVectorEnv(fns, autoreset_mode=mode)
    try:
        return HybridVectorEnv(env, "gymnasium", device)
    except Exception:
        env.close()
        raise
