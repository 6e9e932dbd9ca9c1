"""A tiny hybrid-action env for tests and as proof that the agents are generic.

`HybridToyReach-v0`: a point on a plane moves to a target (continuous velocity) and must
choose the right discrete mode ("press") once it is there. It is pure numpy, steps in
microseconds and is learnable by Hybrid TD3 in a few thousand steps on a CPU, so the test
suite can check learning without a simulator. `action_form` picks one of the three
supported hybrid space forms, so every conversion path runs in a real training loop.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

MOVE, PRESS = 0, 1


class HybridToyReach(gym.Env):
    """**Task**: bring the point within `radius` of the target, then press.

    **Modes**: 0 = move (uses the velocity), 1 = press, 2.. = idle distractors.
    **Reward**: move: 10 x progress towards the disc of half the radius - 0.05 (no shaping
    inside it); press inside the radius: +5 and the episode terminates with success; press
    outside: -0.1; idle: -0.05. Pressing at once beats moving on inside the disc by
    (1 - gamma) 5 + 0.05, a margin the critic can resolve.
    **Randomization**: start and target uniform in [-0.8, 0.8]^2, at least 0.4 apart.
    **Action forms**: "dict" {"mode": Discrete(K), "velocity": Box(2)}; "tuple"
    (Discrete(K), Box(2)); "tuple_per_mode" (Discrete(K), (Box(2) velocity, Box(1) press
    force, Box(1) per idle mode)), where a press only counts with force > 0.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        action_form: str = "dict",
        num_modes: int = 2,
        radius: float = 0.15,
        max_speed: float = 0.1,
        render_mode: str | None = None,
    ) -> None:
        if num_modes < 2:
            raise ValueError(f"num_modes must be >= 2 (move and press), got {num_modes}")
        self.action_form, self.num_modes = action_form, num_modes
        self.radius, self.max_speed, self.render_mode = radius, max_speed, render_mode
        # Bounds of +-max_speed (not +-1) so the [-1, 1] scaling is exercised in training.
        velocity = spaces.Box(-max_speed, max_speed, (2,), np.float32)
        if action_form == "dict":
            self.action_space = spaces.Dict(
                {"mode": spaces.Discrete(num_modes), "velocity": velocity}
            )
        elif action_form == "tuple":
            self.action_space = spaces.Tuple((spaces.Discrete(num_modes), velocity))
        elif action_form == "tuple_per_mode":
            blocks = [velocity] + [spaces.Box(-1.0, 1.0, (1,), np.float32)] * (num_modes - 1)
            self.action_space = spaces.Tuple((spaces.Discrete(num_modes), spaces.Tuple(blocks)))
        else:
            raise ValueError(
                f"unknown action_form {action_form!r}; choose 'dict', 'tuple' or 'tuple_per_mode'"
            )
        self.observation_space = spaces.Box(-np.inf, np.inf, (6,), np.float32)
        self._pos = np.zeros(2)
        self._target = np.zeros(2)

    def _obs(self) -> np.ndarray:
        return np.concatenate([self._pos, self._target, self._target - self._pos]).astype(
            np.float32
        )

    def _distance(self) -> float:
        return float(np.linalg.norm(self._target - self._pos))

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        while True:
            self._pos = self.np_random.uniform(-0.8, 0.8, 2)
            self._target = self.np_random.uniform(-0.8, 0.8, 2)
            if self._distance() >= 0.4:
                break
        return self._obs(), {"success": False, "fail": False}

    def _parse(self, action: Any) -> tuple[int, np.ndarray, float]:
        if self.action_form == "dict":
            return int(action["mode"]), np.asarray(action["velocity"], dtype=np.float64), 1.0
        mode, params = int(action[0]), action[1]
        if self.action_form == "tuple":
            return mode, np.asarray(params, dtype=np.float64), 1.0
        force = float(np.asarray(params[mode]).reshape(-1)[0]) if mode >= PRESS else 1.0
        return mode, np.asarray(params[MOVE], dtype=np.float64), force

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        mode, velocity, force = self._parse(action)
        if np.any(np.isnan(velocity)):
            raise ValueError(f"NaN in the velocity action {velocity}")
        success = False
        if mode == MOVE:
            # Shaping stops at half the radius, well inside the disc where a press succeeds.
            before = max(self._distance() - 0.5 * self.radius, 0.0)
            step = np.clip(velocity, -self.max_speed, self.max_speed)
            self._pos = np.clip(self._pos + step, -1.0, 1.0)
            reward = 10.0 * (before - max(self._distance() - 0.5 * self.radius, 0.0)) - 0.05
        elif mode == PRESS:
            success = self._distance() < self.radius and force > 0.0
            reward = 5.0 if success else -0.1
        else:
            reward = -0.05
        info = {"success": success, "fail": False}
        return self._obs(), float(reward), success, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        size = 64
        image = np.full((size, size, 3), 255, dtype=np.uint8)

        def dot(p: np.ndarray, color: tuple[int, int, int], r: int) -> None:
            cx, cy = ((p + 1.0) * 0.5 * (size - 1)).astype(int)
            image[max(cy - r, 0) : cy + r + 1, max(cx - r, 0) : cx + r + 1] = color

        dot(self._target, (0, 160, 0), 3)
        dot(self._pos, (200, 0, 0), 2)
        return image


def register_toy_envs() -> None:
    """Register `HybridToyReach-v0` with gymnasium (idempotent)."""
    if "HybridToyReach-v0" not in gym.registry:
        gym.register(
            "HybridToyReach-v0",
            entry_point="hybrid_agents.envs.toy:HybridToyReach",
            max_episode_steps=50,
        )


register_toy_envs()
