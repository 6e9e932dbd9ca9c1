"""How often the exploration over modes alone drops a carried target.

    python benchmarks/exploration_drops.py --epsilons 0.1 0.05 0.02 --carry-steps 20 30 40

With suction, an exploratory "off" during a carry lets go of the target. This runs the Hybrid
TD3 family's mode exploration (epsilon-greedy runs of 1..``--hold`` steps, as in training)
with the policy's own mode on at the bound of its head (each other mode keeps
``--min-mode-probability``, which the trainer samples from too), and prints, per epsilon, the
share of envs that took at least one "off" within a carry of each length: the share of
carries the exploration drops before the policy could release at the goal (docs/training.md,
"discrete-epsilon-end").

    python benchmarks/exploration_drops.py --sim-episodes 20

also runs the scripted expert on HybridPut-v1 (UF850, train split, reset seeds 0..N-1) with
the suction off for ``--off-steps`` steps from the fourth step of its carry, then on again
for three, and counts how often the target is still held: whether one exploratory "off" is a
drop or a blip the suction recovers from.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
import tyro
from gymnasium import spaces

from hybrid_agents.algorithms.common import AlgorithmConfig
from hybrid_agents.algorithms.hybrid_td3 import HybridTD3
from hybrid_agents.envs.spaces import HybridActionSpec


@dataclass
class Args:
    epsilons: list[float] = field(default_factory=lambda: [0.1, 0.05, 0.02])
    """Values of --algo.discrete-epsilon (the preset for Pick, Move and Put: 0.1)."""
    carry_steps: list[int] = field(default_factory=lambda: [20, 30, 40])
    """Carry lengths, in env steps."""
    hold: int = 10
    """--algo.mode-hold-steps (the preset: 10)."""
    min_mode_probability: float = 0.01
    """--algo.min-mode-probability, the "off" probability of a saturated head (0: none)."""
    envs: int = 20_000
    seed: int = 0
    sim_episodes: int = 0
    """Expert episodes with an "off" injected mid-carry (0: skip the simulation)."""
    off_steps: int = 1
    """Steps of the injected "off"."""


def drop_share(
    epsilon: float, steps: int, hold: int, envs: int, seed: int, min_probability: float = 0.0
) -> float:
    """The share of `envs` carries of `steps` steps in which exploration chose mode 0 (off),
    the policy's head giving "off" the probability `min_probability`."""
    spec = HybridActionSpec.from_space(spaces.Tuple((spaces.Discrete(2), spaces.Box(-1, 1, (1,)))))
    config = AlgorithmConfig(discrete_epsilon=epsilon, mode_hold_steps=hold)
    algo = HybridTD3(1, spec, config, "cpu", seed=seed)
    off = max(min_probability, 1e-300)  # the policy's mode: suction on
    on = torch.log(torch.tensor([[off, 1.0 - off]], dtype=torch.float64)).float().repeat(envs, 1)
    dropped = torch.zeros(envs, dtype=torch.bool)
    for _ in range(steps):
        dropped |= algo._explore_modes(on) == 0
    return float(dropped.float().mean())


def held_after_off(episodes: int, off_steps: int) -> tuple[int, int]:
    """(still held, lost) over the expert's Put episodes that carried for four steps, with
    the suction off for `off_steps` steps from there, then on for three."""
    import gymnasium as gym

    import maniskill_hybrid  # noqa: F401  (registers the tasks)
    from maniskill_hybrid.expert import ScriptedExpert

    env = gym.make("HybridPut-v1", robot_uids="uf850", object_split="train")
    expert = ScriptedExpert(env)
    held = lost = 0
    for seed in range(episodes):
        env.reset(seed=seed)
        expert.reset()
        carried, start = 0, None
        for t in range(env.unwrapped.time_limit):
            action = expert.act()
            carried += expert.phase == "carry"
            if start is None and carried >= 4:
                start = t
            if start is not None:
                action["suction"] = int(t >= start + off_steps)
            _, _, terminated, truncated, info = env.step(action)
            if start is not None and t == start + off_steps + 2:
                still = bool(torch.as_tensor(info["is_grasped"]).any())
                held, lost = held + still, lost + (not still)
                break
            if bool(torch.as_tensor(terminated).any() or torch.as_tensor(truncated).any()):
                break
    env.close()
    return held, lost


def main(args: Args) -> None:
    if args.hold < 1 or args.envs < 1 or args.off_steps < 1 or min(args.carry_steps, default=0) < 1:
        raise SystemExit(
            "error: --hold, --envs, --off-steps and every --carry-steps must be >= 1, got "
            f"{args.hold}, {args.envs}, {args.off_steps}, {args.carry_steps}"
        )
    if args.sim_episodes < 0:
        raise SystemExit(f"error: --sim-episodes must be >= 0, got {args.sim_episodes}")
    bad = [e for e in args.epsilons if not 0.0 <= e <= 1.0]
    if bad:
        raise SystemExit(f"error: every --epsilons value must be in [0, 1], got {bad}")
    if not 0.0 <= args.min_mode_probability < 0.5:
        raise SystemExit(
            f"error: --min-mode-probability must be in [0, 0.5), got {args.min_mode_probability}"
        )
    print(
        f"carries with an exploratory off (runs of 1..{args.hold} steps, the head's off "
        f"probability {args.min_mode_probability}, {args.envs} envs)"
    )
    print("epsilon  " + "  ".join(f"{s:>4d} steps" for s in args.carry_steps))
    for eps in args.epsilons:
        shares = (
            drop_share(eps, s, args.hold, args.envs, args.seed, args.min_mode_probability)
            for s in args.carry_steps
        )
        print(f"{eps:7.3f}  " + "  ".join(f"{x:10.2f}" for x in shares))
    if args.sim_episodes:
        held, lost = held_after_off(args.sim_episodes, args.off_steps)
        print(
            f"HybridPut-v1 expert, suction off {args.off_steps} step(s) mid-carry, then on: "
            f"still held {held}, lost {lost} (of {held + lost} episodes that carried)"
        )


if __name__ == "__main__":
    main(tyro.cli(Args))
