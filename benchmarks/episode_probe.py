"""One deterministic episode of a checkpoint, step by step: what the policy does and expects.

    python benchmarks/episode_probe.py --checkpoint runs/<run>/checkpoints/last.pt --seed 5

Prints per step the mode, the continuous action, the critics' min Q of the action taken and of
every mode with the same continuous action, the reward, for a bounded mode head its pre-bound
logits over the bound (``z/B``: beyond ~3 the head has saturated and cannot learn) and, on the
robot tasks, the tip-to-surface distance and the contacts that step; then how the episode ended.
For a failure a learning curve cannot explain, such as a policy that saturates joints into a
crash while its critic expects exactly the crash's penalty (docs/benchmarks.md, "The crash
attractor"), or a suction that never switches on because its mode head has saturated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import tyro

from hybrid_agents.analysis.probe import open_probe

CONTACTS = ("arm_table_contact", "cup_table_contact", "self_collision", "arm_object_contact")


@dataclass
class Args:
    checkpoint: str
    """A checkpoint file or run folder."""
    seed: int = 5
    """Reset seed of the episode."""
    object_split: str | None = None
    """Object split (default: the one the checkpoint trained on)."""
    max_steps: int = 100
    """Stop printing after this many steps."""


def _first(infos: dict, key: str) -> float | None:
    return float(np.asarray(infos[key]).reshape(-1)[0]) if key in infos else None


def main(args: Args) -> None:
    probe = open_probe(args.checkpoint, args.object_split, args.seed)
    checkpoint, config, env = probe.checkpoint, probe.config, probe.env
    algorithm, normalizer = probe.agent.algorithm, probe.agent.normalizer
    np.set_printoptions(precision=2, suppress=True, sign=" ")
    obs = env.reset(seed=args.seed)
    print(f"{config.env_id}, {checkpoint['counters']['env_steps']} env steps, seed {args.seed}")
    with torch.no_grad():
        for t in range(args.max_steps):
            norm = normalizer.normalize(obs)
            a_d, a_c = algorithm.act(norm, deterministic=True)
            q = float(algorithm.predict_q(norm, a_c, a_d).min(0).values[0])
            # The value of every mode with the same parameters: which one the critics prefer.
            by_mode = [
                float(algorithm.predict_q(norm, a_c, torch.full_like(a_d, k)).min(0).values[0])
                for k in range(env.spec.num_modes)
            ]
            # The mode head's pre-bound logits over its bound: past ~3 tanh no longer responds.
            actor = getattr(algorithm, "actor", None)
            bound = getattr(actor, "logit_bound", None)
            if bound is not None:
                z = actor.discrete_head(actor.trunk(norm))[0] / bound
            step = env.step(a_d, a_c)
            infos = env.last_infos
            if step.episodes and "final_info" in infos:  # the top level describes the reset
                infos = infos["final_info"]
            gap = _first(infos, "tip_to_object_dist")
            touching = [name for name in CONTACTS if _first(infos, name)]
            print(
                f"{t:3d} mode {int(a_d[0])} a_c {a_c[0].numpy()} Q {q:+6.2f} "
                f"(by mode {' '.join(f'{v:+.2f}' for v in by_mode)}) "
                f"r {float(step.reward[0]):+.3f}"
                + (f" z/B {' '.join(f'{v:+.1f}' for v in z.tolist())}" if bound is not None else "")
                + (f" gap {gap:.3f}" if gap is not None else "")
                + (f" {' '.join(touching)}" if touching else "")
            )
            obs = step.obs
            if step.episodes:
                episode = step.episodes[0]
                print(f"ended: {episode.outcome} after {episode.length} steps, return "
                      f"{episode.episode_return:.2f}, category {episode.category}")  # fmt: skip
                break
    env.close()


if __name__ == "__main__":
    main(tyro.cli(Args))
