"""The training configuration, read by tyro from the command line (`python -m hybrid_agents.train`).

Attribute docstrings become the `--help` text. The whole dataclass is saved as JSON in the
run folder and inside every checkpoint, and `TrainConfig.from_dict` rebuilds it from there.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

import torch

from hybrid_agents.algorithms.common import AlgorithmConfig
from hybrid_agents.envs.vector import SimBackend, Vectorization

MatmulPrecision = Literal["highest", "high", "medium"]
Preset = Literal["task", "none"]


@dataclass
class TrainConfig:
    """Train an agent (Hybrid TD3 by default; hyppo runs the on-policy loop) on a hybrid-action env."""

    env_id: str = "HybridReach-v1"
    """Gymnasium or ManiSkill env id, e.g. HybridReach-v1 (robot tasks) or HybridToyReach-v0 (toy)."""
    preset: Preset = "none"
    """Where the defaults come from: task (the command line's default) = the settings measured for
    --env-id (Pick, Move and Put differ from Reach; hybrid_agents/training/presets.py, shown by
    `--env-id HybridPick-v1 --help`), none = this class's own (Reach's)."""
    robot: str | None = None
    """Robot uid, passed to the env as robot_uids= (robot tasks only; not passed when unset)."""
    object_split: str | None = None
    """Object split, passed to the env as object_split= ("train" or "unseen"; not passed when unset)."""
    env_kwargs: str = "{}"
    """Further gym.make kwargs as a JSON object, e.g. '{"action_form": "tuple"}'."""
    max_episode_steps: int | None = None
    """Override the env's time limit (episodes cut by it are truncated, never terminated)."""
    algorithm: str = "hybrid_td3"
    """Algorithm name: hybrid_td3 (the paper's); its comparisons td3_greedy (HyTD3), ddpg
    (HyDDPG), hysac, hyppo (on-policy), hydatd3, hydarc, hytqc, hyacc; the dedicated
    hybrid-action methods pdqn, mpdqn, paddpg, hybrid_sac, pasac, adsac, td3aq, tsmpdqn
    (docs/training.md)."""
    total_env_steps: int = 1_000_000
    """Env steps to collect in total (all envs together); a resumed run continues to this count."""
    num_envs: int = 1
    """Parallel training envs (processes on the CPU, one GPU batch with physx_cuda)."""
    seed: int = 1
    """Seeds the networks, the exploration noise, the replay sampling and the envs."""
    device: str = "auto"
    """Torch device of the networks and the replay buffer: auto (cuda if available), cpu, cuda, cuda:1, ..."""
    sim_backend: SimBackend = "auto"
    """ManiSkill simulation backend; auto picks physx_cuda when the device is a GPU."""
    vectorization: Vectorization = "auto"
    """Vector env kind: auto (one ManiSkill env on physx_cpu: ManiSkill's own torch wrapper; other
    envs: sync for one env, async processes for more), sync or async (gymnasium's)."""
    run_dir: str | None = None
    """Run folder; default {runs_root}/{env}__{algorithm}__{seed}__{time}. An existing run folder is resumed from its last checkpoint."""
    runs_root: str = "runs"
    """Parent folder of the default run folders."""
    hold_extension_flag: str = ""
    """A boolean ``info`` key (e.g. ``stage_attached``) whose rising edge during an exploratory
    mode run extends that run by 1..``algo.hold_extension_steps`` steps ("": off). Only the
    Hybrid TD3 family holds exploratory modes in runs (``algo.mode_hold_steps`` > 1); the other
    algorithms ignore it, as they ignore ``algo.mode_hold_steps``."""
    demo_episodes: int = 0
    """Scripted-expert episodes played into the replay buffer before training (robot tasks only;
    beyond the paper)."""
    demo_ratio: float = 0.0
    """With --demo-episodes: the fraction of every batch drawn from the demonstrations, kept in a
    buffer of their own (0: they are only the first rows of the replay buffer)."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity in transitions."""
    batch_size: int = 256
    """Transitions per gradient update."""
    learning_starts: int = 5_000
    """Env steps of uniformly random actions (warm-up) before the policy acts and learning starts."""
    replay_ratio: float = 1.0
    """Gradient updates per collected transition (TD3: 1); with N envs a vector step makes N * ratio updates."""
    eval_interval: int = 10_000
    """Evaluate the deterministic policy every this many env steps (and at the end); 0 disables periodic evaluation."""
    eval_episodes: int = 10
    """Episodes per periodic evaluation."""
    num_eval_envs: int = 1
    """Parallel envs of the separate evaluation env."""
    checkpoint_interval: int = 50_000
    """Write checkpoints/last.pt every this many env steps (and at the end)."""
    save_buffer: bool = False
    """Also save the replay buffer (checkpoints/buffer.pt, can be large) so a resume continues with it."""
    log_interval: int = 1_000
    """Log train/, losses/ and time/ metrics every this many env steps."""
    tensorboard: bool = True
    """Write TensorBoard event files into the run folder."""
    progress_bar: bool = True
    """Show a tqdm progress bar with steps, episodes, success and speed."""
    torch_threads: int | None = None
    """CPU threads of torch. Default: 1 on the CPU (a second thread gains little for these network
    sizes and slows down badly on a busy machine), torch's own choice on a GPU."""
    matmul_precision: MatmulPrecision = "medium"
    """torch.set_float32_matmul_precision for the run: "medium" lets float32 matrix products
    run in bfloat16 with float32 accumulation where the hardware has fast units for it (CPUs with
    AMX or AVX512-BF16; GPUs: TF32), "highest" keeps full float32 (docs/benchmarks.md)."""
    torch_compile: bool = False
    """torch.compile the networks (helps on GPUs; on a CPU measure first)."""
    normalize_observations: bool = True
    """Standardise observations with running Welford statistics (the paper's normaliser)."""
    obs_clip: float | None = 10.0
    """Clip normalised observations to +-this; None disables."""
    obs_std_floor: float = 0.1
    """Normalise by max(sigma, this) + eps (0: the paper's formula), so that features that barely
    vary (object-to-goal height in Reach, the suction-attached flag) are not blown up to unit
    scale (docs/benchmarks.md)."""
    bias_tail_tolerance: float = 0.01
    """Estimation bias: pairs of truncated episodes count as exact only when gamma^(steps left) <= this."""
    algo: AlgorithmConfig = field(default_factory=AlgorithmConfig)
    """Hyperparameters of the algorithm."""

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Rebuild from `to_dict` output (JSON or a checkpoint); unknown keys are errors."""
        data = dict(data)
        algo = dict(data.pop("algo", {}))
        if "hidden_sizes" in algo:
            algo["hidden_sizes"] = tuple(algo["hidden_sizes"])
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown config keys {unknown}")
        return cls(**data, algo=AlgorithmConfig(**algo))


def resolve_device(device: str) -> torch.device:
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    resolved = torch.device(device)
    if resolved.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {device!r} requested but CUDA is not available")
    return resolved


def default_run_name(config: TrainConfig) -> str:
    """{env}__{algorithm}__{seed}__{unix time}, CleanRL's convention."""
    return f"{config.env_id}__{config.algorithm}__{config.seed}__{int(time.time())}"


@contextmanager
def matmul_precision(precision: MatmulPrecision) -> Iterator[None]:
    """Set torch's float32 matmul precision for a block and restore the previous one."""
    previous = torch.get_float32_matmul_precision()
    torch.set_float32_matmul_precision(precision)
    try:
        yield
    finally:
        torch.set_float32_matmul_precision(previous)
