"""Where a control step of one task goes: cProfile over random-action steps, resets included.

CPU time (``time.process_time``) is counted, so a busy machine changes the totals less than the
split between functions; ``--torch-threads`` shows what torch's thread count does to it.

    python benchmarks/step_profile.py --env-id HybridPick-v1 --steps 1000
    python benchmarks/step_profile.py --env-id HybridPick-v1 --steps 1000 --pool-size 8
"""

from __future__ import annotations

import cProfile
import pstats
import time
from dataclasses import dataclass

import gymnasium as gym
import mani_skill.envs  # noqa: F401
import torch
import tyro

import maniskill_hybrid  # noqa: F401  (registers the tasks)


@dataclass
class Args:
    env_id: str = "HybridPick-v1"
    steps: int = 1000
    robot: str = "uf850"
    pool_size: int | None = None
    """Object pool of the hybrid tasks (default: the whole split)."""
    torch_threads: int = 1
    """CPU threads of torch; 0: torch's own default."""
    top: int = 15
    """Functions listed, by their own time."""


def main(args: Args) -> None:
    if args.steps < 1 or args.torch_threads < 0 or args.top < 1:
        raise ValueError(
            f"need --steps >= 1, --torch-threads >= 0, --top >= 1; got {args.steps}, "
            f"{args.torch_threads}, {args.top}"
        )
    if args.torch_threads:
        torch.set_num_threads(args.torch_threads)
    kwargs = {} if args.pool_size is None else {"pool_size": args.pool_size}
    if args.env_id != "PickCube-v1":
        kwargs["robot_uids"] = args.robot
    env = gym.make(
        args.env_id, obs_mode="state", sim_backend="physx_cpu", render_backend="cpu", **kwargs
    )
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(20):  # warm-up
        env.step(env.action_space.sample())
    env.reset(seed=1)
    profile, resets = cProfile.Profile(time.process_time), 0
    start = time.process_time()
    profile.enable()
    for _ in range(args.steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if bool(terminated.any() or truncated.any()):
            env.reset()
            resets += 1
    profile.disable()
    cpu = time.process_time() - start
    env.close()
    print(
        f"{args.env_id}: {args.steps / cpu:.1f} steps per CPU second (profiled), {resets} resets, "
        f"torch threads {torch.get_num_threads()}"
    )
    pstats.Stats(profile).sort_stats("tottime").print_stats(args.top)


if __name__ == "__main__":
    main(tyro.cli(Args))
