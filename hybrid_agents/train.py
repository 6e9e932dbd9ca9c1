"""Train an agent: `python -m hybrid_agents.train --env-id HybridReach-v1 --robot uf850`.

Run `python -m hybrid_agents.train --help` for every flag; the defaults are the task's
(`--env-id HybridPick-v1 --help` shows Pick's, hybrid_agents/training/presets.py). A run folder holds config.json,
TensorBoard events, metrics.csv, learning_curve.png, estimation_bias.png and
checkpoints/{last,best}.pt; running again with the same --run-dir resumes it.
"""

from __future__ import annotations

import json
import sys

from hybrid_agents.envs.spaces import UnsupportedSpaceError
from hybrid_agents.envs.vector import UnknownEnvError
from hybrid_agents.training.checkpoint import CheckpointError, ResultWriteError
from hybrid_agents.training.off_policy import train
from hybrid_agents.training.presets import config_from_cli
from hybrid_agents.training.run_lock import RunFolderBusyError


def main(argv: list[str] | None = None) -> int:
    try:
        config = config_from_cli(argv)
        summary = train(config)
    except (
        UnknownEnvError,
        UnsupportedSpaceError,
        CheckpointError,
        RunFolderBusyError,
        ValueError,
    ) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except ResultWriteError as err:  # e.g. a full disk: the last good checkpoint is kept
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(summary, indent=2))
    return 130 if summary["interrupted"] else 0  # 128 + SIGINT, as shells report an interrupt


if __name__ == "__main__":
    sys.exit(main())
