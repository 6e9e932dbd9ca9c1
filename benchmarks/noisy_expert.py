"""How forgiving a task is: the scripted expert with Gaussian noise on its joint velocities.

    python benchmarks/noisy_expert.py --env-id HybridPick-v1 --sigmas 0.1 0.2 --episodes 20
    python benchmarks/noisy_expert.py --env-id HybridPick-v1 --cup-table-contact-fails
    python benchmarks/noisy_expert.py --env-id HybridPut-v1 --sigmas 0 0.1 0.2 --random \
        --env-kwargs '{"terminate_on": ["joint_limit", "object_out_of_workspace"]}'

Prints, per noise level, how the episodes ended (success, time-out, or the failure reason)
and, for terminations on the table, which robot link touched it. This is how the termination
rule was chosen: with the cup's table contacts ending the episode, every table termination
was the cup's (``--cup-table-contact-fails`` restores that rule for comparison).

It also counts the steps with each kind of contact (``CONTACT_KINDS``) before the first attach
and after it: the contacts an exploring policy meets near its target, which the ``collision``
penalty charges unless ``collision_contacts`` leaves them out. ``--random`` adds a row for
uniformly random actions, what a run's warm-up meets.
"""

from __future__ import annotations

import collections
import json
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import tyro

import maniskill_hybrid  # noqa: F401  (registers the tasks)
from maniskill_hybrid.contacts import TOUCH_SEPARATION
from maniskill_hybrid.expert import ScriptedExpert
from maniskill_hybrid.tasks.base import FAIL_REASONS, HybridTaskEnv


@dataclass
class Args:
    env_id: str = "HybridPick-v1"
    robot: str = "uf850"
    sigmas: tuple[float, ...] = (0.0, 0.1, 0.2, 0.4)
    episodes: int = 20
    cup_table_contact_fails: bool = False
    """End the episode when the cup touches the table (the stricter rule)."""
    seed: int = 0
    env_kwargs: str = "{}"
    """JSON of further env kwargs, e.g. the training preset's ``terminate_on``."""
    random: bool = False
    """Also run uniformly random actions (the row ``random``)."""


CONTACT_KINDS = ("arm_table_contact", "cup_table_contact", "self_collision", "arm_object_contact")
"""The ``info`` flags of the four contact kinds (``collision_contacts`` names them without
``_contact``)."""


class ContactSteps:
    """Steps with each contact kind, before the episode's first attach and after it."""

    def __init__(self) -> None:
        self.steps = collections.Counter()
        self.episodes = collections.Counter()

    def episode(self) -> None:
        self._attached, self._seen = False, set()

    def step(self, info: dict) -> None:
        self._attached = self._attached or bool(info.get("stage_attached", [False])[0])
        phase = "after attach" if self._attached else "before attach"
        self.steps[phase] += 1
        for kind in CONTACT_KINDS:
            if bool(info[kind][0]):
                self.steps[(phase, kind)] += 1
                if (phase, kind) not in self._seen:
                    self._seen.add((phase, kind))
                    self.episodes[(phase, kind)] += 1

    def lines(self) -> list[str]:
        return [
            f"  {phase}: {self.steps[phase]} steps; "
            + ", ".join(
                f"{kind} {self.steps[(phase, kind)]} (in {self.episodes[(phase, kind)]} episodes)"
                for kind in CONTACT_KINDS
            )
            for phase in ("before attach", "after attach")
        ]


def table_links(base) -> list[str]:
    """Robot links touching the table or floor now."""
    links, hits = base.contacts._link_set, []
    for contact in base.scene.px.get_contacts():
        a, b = contact.bodies[0].entity.name, contact.bodies[1].entity.name
        if (a in links) == (b in links) or not any(
            p.separation < TOUCH_SEPARATION for p in contact.points
        ):
            continue
        link, other = (a, b) if a in links else (b, a)
        if other in base.contacts.obstacle_names:
            hits.append(link)
    return hits


def main(args: Args) -> None:
    HybridTaskEnv.cup_table_contact_fails = args.cup_table_contact_fails
    extra = json.loads(args.env_kwargs)
    if not isinstance(extra, dict):
        raise ValueError(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
    env = gym.make(
        args.env_id,
        robot_uids=args.robot,
        obs_mode="state",
        sim_backend="physx_cpu",
        render_backend="cpu",
        **extra,
    )
    base, expert = env.unwrapped, ScriptedExpert(env)
    rng = np.random.default_rng(args.seed)
    print(
        f"{args.env_id} {args.robot}, cup-table contact {'ends' if args.cup_table_contact_fails else 'does not end'} the episode"
    )
    env.action_space.seed(args.seed)
    for sigma in [*args.sigmas, *(["random"] if args.random else [])]:
        outcomes, links = collections.Counter(), collections.Counter()
        contacts = ContactSteps()
        for episode in range(args.episodes):
            env.reset(seed=args.seed + episode)
            expert.reset()
            contacts.episode()
            for _ in range(base.time_limit):
                if sigma == "random":
                    action = env.action_space.sample()
                else:
                    action = expert.act()
                    noise = rng.normal(0.0, sigma, action["joint_vel"].shape)
                    action["joint_vel"] = np.clip(action["joint_vel"] + noise, -1, 1).astype(
                        np.float32
                    )
                _, _, terminated, truncated, info = env.step(action)
                contacts.step(info)
                if bool(terminated[0] or truncated[0]):
                    break
            if bool(info["success"][0]):
                outcome = "success"
            elif bool(info["fail"][0]):
                outcome = FAIL_REASONS[int(info["fail_reason"][0])]
                if outcome == "arm_table_contact":
                    links.update(table_links(base))
            else:
                outcome = "timeout"
            outcomes[outcome] += 1
        print(
            ("random actions: " if sigma == "random" else f"sigma {sigma}: ")
            + ", ".join(f"{k} {v}" for k, v in outcomes.most_common())
            + (f"; links on the table: {dict(links)}" if links else "")
        )
        print("\n".join(contacts.lines()))
    env.close()


if __name__ == "__main__":
    main(tyro.cli(Args))
