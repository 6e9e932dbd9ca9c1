"""Where a Put policy's episodes end, and how fast the target moves when it is let go.

    python benchmarks/release_probe.py --checkpoint runs/put_s150/seed1 --episodes 100

Runs the deterministic policy of a checkpoint on reset seeds ``--first-seed`` onwards and sorts
each episode into one class: success, never attached, attached and held to the end, or let go
without success, split by the env's Put stages into let go elsewhere (dropped on the way, or
every let-go of an env without a goal region), let go in the region and left it (slid or
rolled out, or still moving at the time limit), and let go in the region and still in it but
not resting upright (tipped over). For the episodes that let go it records, on the first step
without the suction, the target's speed (and its horizontal and vertical parts), its height
above the goal (its resting height) and its horizontal distance from the goal. An
evaluation's stage funnel says how many episodes reached a stage; this says which of them
fail after letting go, on which shapes, and whether the target was thrown (fast sideways),
dropped (from high up) or set down (docs/benchmarks.md, "Put with a larger success bonus").
"""

from __future__ import annotations

import collections
import statistics
from dataclasses import dataclass

import numpy as np
import torch
import tyro

from hybrid_agents.analysis.probe import open_probe

LET_GO_MISSES = ("let go elsewhere", "left the region", "tipped in it")
CLASSES = ("success", "never attached", "held to the end", *LET_GO_MISSES)
LET_GO = {
    "speed": "speed m/s",
    "horizontal": "horizontal m/s",
    "vertical": "vertical m/s",
    "height": "height m",
    "xy_distance": "xy distance m",
}
"""What `run_episode` records at the let-go (key -> column title)."""


@dataclass
class Args:
    checkpoint: str
    """A checkpoint file or run folder."""
    episodes: int = 100
    """How many episodes (reset seeds first_seed, first_seed + 1, ...)."""
    first_seed: int = 0
    object_split: str | None = None
    """Object split (default: the one the checkpoint trained on)."""


def _scalar(infos: dict, key: str) -> np.ndarray:
    return np.asarray(infos[key]).reshape(-1)


def let_go_state(infos: dict, goal: np.ndarray) -> dict[str, float]:
    """The target's motion and place on the first step without the suction (keys: LET_GO)."""
    velocity = _scalar(infos, "state_obj_vel")[:3]
    position = _scalar(infos, "state_obj")[:3]
    return {
        "speed": float(np.linalg.norm(velocity)),
        "horizontal": float(np.linalg.norm(velocity[:2])),
        "vertical": float(velocity[2]),
        "height": float(position[2] - goal[2]),
        "xy_distance": float(np.linalg.norm(position[:2] - goal[:2])),
    }


def run_episode(env, agent, seed: int) -> dict:
    """One deterministic episode: its class, category and the target's state at the first let-go."""
    obs = env.reset(seed=seed)
    goal = getattr(env.env.unwrapped, "goal_pos", None)  # drawn at the reset; None: not a task
    goal = None if goal is None else goal[0].cpu().numpy().copy()
    attached_before = ever_attached = False
    release = None
    with torch.no_grad():
        while True:
            a_d, a_c = agent.algorithm.act(agent.normalizer.normalize(obs), deterministic=True)
            step = env.step(a_d, a_c)
            infos = env.last_infos
            if step.episodes and "final_info" in infos:  # the top level describes the reset
                infos = infos["final_info"]
            if "stage_attached" not in infos:
                raise SystemExit(
                    "error: the env reports no attach stage (info 'stage_attached'); the "
                    "release probe is for HybridPick-v1, HybridMove-v1 and HybridPut-v1"
                )
            attached = bool(_scalar(infos, "stage_attached")[0])
            if attached_before and not attached and release is None:
                release = let_go_state(infos, goal)
            attached_before, ever_attached = attached, ever_attached or attached
            obs = step.obs
            if step.episodes:
                episode = step.episodes[0]
                key = "stage_still_in_region"  # Put's; Pick and Move have none
                at_rest = key in infos and bool(_scalar(infos, key)[0])
                break
    let_go = release is not None
    kind = classify(episode.success, ever_attached, let_go, episode.stages, at_rest)
    return {"class": kind, "category": episode.category, "release": release}


def classify(
    success: bool, ever_attached: bool, let_go: bool, stages: dict[str, bool], at_rest: bool
) -> str:
    """An episode's class (one of CLASSES).

    ``stages``: the stages the episode ever reached; ``at_rest``: whether on its last step the
    released target lay still in the region (Put's ``still_in_region`` then, not ever: a
    target let go from a still hover is still on that step and may fall and roll out).
    """
    if success:
        return "success"
    if not ever_attached:
        return "never attached"
    if not let_go:
        return "held to the end"
    if at_rest:  # came to rest in the region, yet not at its resting height
        return "tipped in it"
    if stages.get("released_in_region"):
        return "left the region"
    return "let go elsewhere"


def main(args: Args) -> None:
    if args.episodes < 1:
        raise SystemExit(f"error: --episodes must be >= 1, got {args.episodes}")
    probe = open_probe(args.checkpoint, args.object_split, args.first_seed)
    env, agent = probe.env, probe.agent
    results = [run_episode(env, agent, args.first_seed + i) for i in range(args.episodes)]
    env.close()
    steps = probe.checkpoint["counters"]["env_steps"]
    print(f"{probe.config.env_id}, {steps} env steps, split {probe.split}, "
          f"reset seeds {args.first_seed}-{args.first_seed + args.episodes - 1}")  # fmt: skip
    for kind in CLASSES:
        chosen = [r for r in results if r["class"] == kind]
        by_category = collections.Counter(r["category"] for r in chosen)
        line = f"{kind:>20}: {len(chosen):3d}"
        if kind != "success":
            line += "  " + ", ".join(f"{c} {n}" for c, n in by_category.most_common())
        print(line)
    print("at the let-go (medians):")
    print(f"{'':>20}  " + "  ".join(f"{title:>14}" for title in LET_GO.values()))
    for kind in ("success", *LET_GO_MISSES):
        states = [r["release"] for r in results if r["class"] == kind and r["release"]]
        if states:
            medians = (statistics.median(s[key] for s in states) for key in LET_GO)
            print(f"{kind:>20}  " + "  ".join(f"{m:14.3f}" for m in medians))


if __name__ == "__main__":
    main(tyro.cli(Args))
