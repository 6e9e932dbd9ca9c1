"""Train an agent: `python -m hybrid_agents.train --env-id HybridReach-v1 --robot uf850`.

Run `python -m hybrid_agents.train --help` for every flag. A run folder holds config.json,
TensorBoard events, metrics.csv, learning_curve.png, estimation_bias.png and
checkpoints/{last,best}.pt; running again with the same --run-dir resumes it.
"""

from __future__ import annotations

import json
import sys

import tyro

from hybrid_agents.checkpoint import CheckpointError
from hybrid_agents.config import TrainConfig
from hybrid_agents.envs import UnknownEnvError
from hybrid_agents.off_policy import train
from hybrid_agents.spaces import UnsupportedSpaceError


def main(argv: list[str] | None = None) -> int:
    config = tyro.cli(TrainConfig, args=argv)
    try:
        summary = train(config)
    except (UnknownEnvError, UnsupportedSpaceError, CheckpointError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
