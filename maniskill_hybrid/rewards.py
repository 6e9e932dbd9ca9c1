"""The paper's reward: three stage rewards minus six penalties (and two opt-in ones), over 10.

    R_t = (sum_i W_i r_i - sum_j W_j c_j + W_success * success) / scale

Stage rewards (``r``):

- ``approach``: progress of the suction tip toward the target's surface.
- ``transport``: progress of the held target toward the goal (zero until it is held).
- ``velocity``: the held target's velocity along the goal direction, clipped, in [-1, 1]. In
  the ``arrive`` form (env kwarg ``velocity_form="arrive"``) speed past a limit that falls to
  zero at the goal costs twice what speed toward it pays;
  ``arrive_xy`` does the same in the table's plane, so lifting and lowering are not charged.
  The ``settle_xy`` form pays the horizontal speed toward the goal while the target is held
  further than ``slow_radius`` from it, and charges any horizontal speed closer in (and, for
  Put, after the release in the region): the carry is paid as before, only the arrival costs.

``approach`` and ``transport`` are written as potential differences, ``r = phi(s') - phi(s)``
(Ng et al., 1999), and ``phi(s') = 0`` when ``s'`` is a failure. The paper's episodes
terminate on success: with positive "closeness" rewards an agent would rather hover just short
of success and keep collecting them, and with termination on failure it would keep the shaping
it had gathered when it crashes. Potential differences pay nothing for hovering, a failure
gives back all the shaping collected, and the ``success`` bonus (an addition to the paper's
nine terms, stated here and reported in ``info`` like the others) pays for finishing.
``transport`` counts from the first contact on (held, or held and released), so that Put's
release at the goal keeps its value.

The ``level`` form (env kwarg ``reward_form="level"``) pays the same two potentials every
step instead, as ManiSkill's staged dense rewards do: being close, holding, and holding near
the goal are worth more each step than the stage before, a failure ends that stream, and a
success pays the best level for a whole episode on top of its bonus (``success_weight``).

Penalties (``c``, each in [0, 1]): ``collision`` (arm with table/floor, itself, other objects),
``timeout`` (the last step of an episode that ran out), ``inclination`` (cup axis away from
straight down), ``jerk`` (change of the continuous action), ``tilt`` (target rotated away from
its initial upright) and ``workspace`` (tip or target outside the workspace box). A seventh,
``drop`` (weight 0 by default, an addition to the paper like ``success``), charges a let-go by
the height the target's bottom is above the table on the step of the release
(``drop_height``): Put's policies that drop their targets from a few centimetres lose the tall
and round ones, which a set-down on the table puts. An eighth, ``throw`` (weight 0 by default,
also an addition), charges a let-go by the target's horizontal speed on that step
(``throw_speed``): Put's policies that let go moving sideways slide their targets out of the
goal region.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch

STAGE_TERMS = ("approach", "transport", "velocity")
PENALTY_TERMS = (
    "collision",
    "timeout",
    "inclination",
    "jerk",
    "tilt",
    "workspace",
    "drop",
    "throw",
)
REWARD_MODES = ("dense", "normalized_dense", "sparse", "none")
REWARD_FORMS = ("progress", "level")
"""How ``approach`` and ``transport`` pay: ``progress`` = potential differences (paid once, given
back on a failure); ``level`` = the potentials themselves, paid every step (see ``level_weights``)."""
VELOCITY_FORMS = ("toward_goal", "arrive", "arrive_xy", "settle_xy")
"""What the ``velocity`` term pays: ``toward_goal`` = the held target's speed toward the goal,
everywhere; ``arrive`` = the same, less the speed past a limit that falls to zero at the goal
(``arrival_velocity``); ``arrive_xy`` = ``arrive`` on the velocity's and the goal offset's
horizontal parts (for goals on the table, whose 3-D direction points down into the lift);
``settle_xy`` = horizontal speed toward the goal far out, any horizontal speed charged near it
(``settle_velocity``)."""


@dataclass(frozen=True)
class RewardWeights:
    """Weights of every term; the sum is divided by ``scale`` (10 in the paper)."""

    approach: float = 10.0
    transport: float = 20.0
    velocity: float = 0.5
    collision: float = 5.0
    timeout: float = 5.0
    inclination: float = 0.5
    jerk: float = 0.5
    tilt: float = 0.5
    workspace: float = 1.0
    drop: float = 0.0
    throw: float = 0.0
    success: float = 10.0
    scale: float = 10.0

    def __post_init__(self):
        for name, value in asdict(self).items():
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value < 0
            ):
                raise ValueError(f"reward weight {name}={value!r} must be a finite number >= 0")
        if self.scale == 0:
            raise ValueError(
                "reward weight scale=0: the reward is divided by it; use a positive scale"
            )

    @classmethod
    def from_any(cls, value: RewardWeights | dict | None) -> RewardWeights:
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, dict):
            unknown = set(value) - set(asdict(cls()))
            if unknown:
                raise ValueError(
                    f"Unknown reward weight(s) {sorted(unknown)}; allowed: {sorted(asdict(cls()))}"
                )
            return cls(**value)
        raise ValueError(
            f"reward_weights must be a RewardWeights or a dict, got {type(value).__name__}"
        )


def closeness(distance: torch.Tensor, far: float = 0.3, near: float = 0.04) -> torch.Tensor:
    """A potential in [0, 1]: 1 at distance 0, a broad slope for far and a sharp one for near."""
    return 1 - 0.5 * (torch.tanh(distance / far) + torch.tanh(distance / near))


def level_weights() -> RewardWeights:
    """Default weights of the ``level`` form: the stage weights a tenth of ``progress``'s, so that
    a step's best stage reward (0.3 after scaling) stays below one collision's penalty (0.5)."""
    return RewardWeights(approach=1.0, transport=2.0)


def success_weight(w: RewardWeights, form: str = "progress", time_limit: int = 100) -> float:
    """The success term's weight before scaling. In the ``level`` form a success also pays the
    best stage level (approach + transport at 1) for ``time_limit`` steps: success ends the
    episode, and without this an agent would rather hover short of it collecting levels."""
    if form not in REWARD_FORMS:
        raise ValueError(f"Unknown reward form {form!r}; allowed: {REWARD_FORMS}")
    if form == "level":
        return w.success + time_limit * (w.approach + w.transport)
    return w.success


def signed_weights(w: RewardWeights, form: str = "progress", time_limit: int = 100) -> torch.Tensor:
    """[9 + 1] weights of (stage terms, penalty terms, success), signs included, over scale."""
    values = (
        [getattr(w, k) for k in STAGE_TERMS]
        + [-getattr(w, k) for k in PENALTY_TERMS]
        + [success_weight(w, form, time_limit)]
    )
    return torch.tensor(values, dtype=torch.float32) / w.scale


def combine(
    terms: dict[str, torch.Tensor], success: torch.Tensor, w: RewardWeights | torch.Tensor
) -> torch.Tensor:
    """Weighted sum of the terms in ``info`` units: the dense reward (one matrix product)."""
    weights = signed_weights(w) if isinstance(w, RewardWeights) else w
    columns = [terms[k] for k in STAGE_TERMS + PENALTY_TERMS] + [success.float()]
    return torch.stack(columns, dim=1) @ weights


def success_reward(w: RewardWeights, form: str = "progress", time_limit: int = 100) -> float:
    """The success bonus after scaling: normalized_dense divides by it (a success step ~ 1)."""
    return success_weight(w, form, time_limit) / w.scale


def toward_goal_velocity(velocity: torch.Tensor, to_goal: torch.Tensor, max_speed: float = 0.5):
    """[N] speed along ``to_goal`` (a unit vector) over ``max_speed``, clipped to [-1, 1]."""
    return ((velocity * to_goal).sum(-1) / max_speed).clamp(-1, 1)


def arrival_velocity(
    velocity: torch.Tensor,
    to_goal: torch.Tensor,
    distance: torch.Tensor,
    max_speed: float = 0.5,
    slow_radius: float = 0.15,
) -> torch.Tensor:
    """[N] in [-1, 1]: speed toward the goal pays as in ``toward_goal_velocity``, but speed
    past a limit proportional to the distance (``max_speed`` at ``slow_radius``, 0 at the
    goal) costs 2 per m/s. A target carried in fast and let go over the goal lands fast and
    slides; this pays for arriving slowly instead (Put's policies threw their targets). The
    limit has no cap further out: a cap (``max_speed`` beyond ``slow_radius``) also charged
    fast moves far from the goal, and the Put policies it trained were slow to carry."""
    limit = max_speed * distance / slow_radius
    along = (velocity * to_goal).sum(-1)
    excess = (torch.linalg.norm(velocity, dim=-1) - limit).clamp(min=0)
    return ((along - 2 * excess) / max_speed).clamp(-1, 1)


def settle_velocity(
    velocity: torch.Tensor,
    to_goal: torch.Tensor,
    distance: torch.Tensor,
    max_speed: float = 0.5,
    slow_radius: float = 0.1,
    settle_speed: float = 0.25,
) -> torch.Tensor:
    """[N] in [-1, 1]: beyond ``slow_radius`` the speed along ``to_goal`` over ``max_speed``;
    within it minus the speed over ``settle_speed`` (any direction). Put's policies let go of
    targets still sliding sideways at 0.27-0.36 m/s, which slid out of the region; ``arrival_velocity``
    charges that speed too, but it also charges a noisy carry far from the goal, and the runs it
    trained were slow to carry at all. This one leaves the carry as ``toward_goal`` pays it."""
    settle = -(torch.linalg.norm(velocity, dim=-1) / settle_speed).clamp(max=1)
    return torch.where(
        distance < slow_radius, settle, toward_goal_velocity(velocity, to_goal, max_speed)
    )


def inclination(axis: torch.Tensor) -> torch.Tensor:
    """(1 - cos(angle between the cup axis and straight down)) / 2, in [0, 1]."""
    return (1 + axis[..., 2]) / 2


def jerk(action: torch.Tensor, previous: torch.Tensor) -> torch.Tensor:
    """Mean squared change of the continuous action, scaled to [0, 1]."""
    return ((action - previous) ** 2).mean(dim=-1) / 4


def drop_height(bottom_height: torch.Tensor, full: float = 0.1) -> torch.Tensor:
    """[N] in [0, 1]: the target's bottom height above the table over ``full`` (0.1 m), clipped;
    ``bottom_height`` is its centre's height less its half extent along z, as the scripted
    expert measures it before it lets go (under 8 mm)."""
    return (bottom_height / full).clamp(0.0, 1.0)


def throw_speed(velocity: torch.Tensor, full: float = 0.5) -> torch.Tensor:
    """[N] in [0, 1]: the horizontal speed of ``velocity`` ([N, 3], m/s) over ``full`` (0.5 m/s),
    clipped. Put's from-scratch policies whose targets left the goal region let go at 0.21-0.50
    m/s sideways (per-seed medians), their successes at 0.12-0.19 (docs/benchmarks.md)."""
    return (torch.linalg.norm(velocity[:, :2], dim=-1) / full).clamp(0.0, 1.0)


def tilt(up: torch.Tensor, initial_up: torch.Tensor) -> torch.Tensor:
    """(1 - cos(angle between the object's up axis now and at the start)) / 2, in [0, 1]."""
    return (1 - (up * initial_up).sum(-1).clamp(-1, 1)) / 2
