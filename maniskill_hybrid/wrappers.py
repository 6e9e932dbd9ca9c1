"""Wrappers that make ManiSkill's tools work with the hybrid (Dict) action space.

ManiSkill's ``RecordEpisode`` samples the env's ``single_action_space`` and stacks actions as
arrays, which fails on a ``Dict`` space (``'dict' has no repeat``). :class:`RecordEpisode`
here records the same videos and trajectories while the env keeps its hybrid ``Dict`` space:
actions are written to the trajectory file in the flat form ``[joint_vel..., suction]``
(suction -1 off / +1 on), which the tasks also accept, so the file replays with ManiSkill's
tools on an env made with ``action_space_format="box"``.
"""

from __future__ import annotations

import gymnasium as gym
from mani_skill.utils.wrappers.record import RecordEpisode as ManiSkillRecordEpisode

from .spaces import action_spaces, to_flat


class FlatActionView(gym.Wrapper):
    """Advertises the flat Box action space; actions pass through (the env accepts both)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        base = env.unwrapped
        self.single_action_space, self.action_space = action_spaces(
            base.agent.dof, base.num_envs, "box"
        )


class RecordEpisode(ManiSkillRecordEpisode):
    """ManiSkill's RecordEpisode for hybrid tasks: takes dict or flat actions, stores flat ones."""

    def __init__(self, env: gym.Env, output_dir: str, **kwargs):
        hybrid_single = env.get_wrapper_attr("single_action_space")
        hybrid_batched = env.action_space
        super().__init__(FlatActionView(env), output_dir, **kwargs)
        self.single_action_space, self.action_space = hybrid_single, hybrid_batched

    def step(self, action):
        base = self.env.unwrapped
        return super().step(to_flat(action, base.agent.dof, base.num_envs, base.device))
