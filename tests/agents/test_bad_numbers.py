"""Every numeric training flag is checked before work starts: exit code 2, a message naming the
flag, the value and the range, and no run folder written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hybrid_agents import train

BAD = [
    (["--batch-size", "0"], r"--batch-size 0 is outside the allowed range \[1, inf\]"),
    (["--total-env-steps", "-5"], r"--total-env-steps -5"),
    (["--replay-ratio", "-1"], r"--replay-ratio -1.0 is outside the allowed range \(0, inf\)"),
    (["--algo.gamma", "2"], r"--algo.gamma 2.0 is outside the allowed range \[0, 1\)"),
    (["--algo.gamma", "nan"], r"--algo.gamma must be a number, got nan"),
    (["--log-interval", "-5"], r"--log-interval -5"),
    (["--checkpoint-interval", "0"], r"--checkpoint-interval 0"),
    (["--eval-episodes", "0"], r"--eval-episodes 0"),
    (["--num-envs", "0"], r"--num-envs 0"),
    (["--buffer-size", "0"], r"--buffer-size 0"),
    (["--algo.hidden-sizes"], r"--algo.hidden-sizes must be one or more positive integers"),
    (["--algo.tau", "0"], r"--algo.tau 0.0"),
    (["--demo-ratio", "0.5"], r"--demo-ratio 0.5 needs --demo-episodes > 0"),
    (
        ["--demo-ratio", "1.0", "--demo-episodes", "2"],
        r"--demo-ratio 1.0 is outside the allowed range \[0, 1\)",
    ),
    (["--algo.hold-extension-steps", "-1"], r"--algo.hold-extension-steps -1 is outside"),
    (["--algo.logit-saturation-penalty", "-1"], r"--algo.logit-saturation-penalty -1.0 is outside"),
    (
        ["--algo.exploration-noise-correlation", "1"],
        r"--algo.exploration-noise-correlation 1.0 is outside the allowed range \[0, 1\)",
    ),
    (
        ["--algo.exploration-noise-end", "0.1"],
        r"--algo.exploration-noise-decay-updates 0 is outside the allowed range \[1, inf\]",
    ),
    (
        ["--algo.exploration-noise-end", "-0.1", "--algo.exploration-noise-decay-updates", "9"],
        r"--algo.exploration-noise-end -0.1 is outside",
    ),
    (
        ["--algo.discrete-epsilon-end", "0.02"],
        r"--algo.discrete-epsilon-decay-updates 0 is outside the allowed range \[1, inf\]",
    ),
    (
        ["--algo.discrete-epsilon-end", "1.5", "--algo.discrete-epsilon-decay-updates", "9"],
        r"--algo.discrete-epsilon-end 1.5 is outside the allowed range \[0, 1\]",
    ),
]


@pytest.mark.parametrize("args, message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_number_is_refused_before_work(args, message, tmp_path: Path, capsys) -> None:
    run_dir = tmp_path / "run"
    code = train.main(["--env-id", "HybridToyReach-v0", "--run-dir", str(run_dir), *args])
    assert code == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert not run_dir.exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--num-trials", "0"], r"--num-trials must be an integer >= 1, got 0"),
        (["--num-envs", "0"], r"--num-envs must be an integer >= 1, got 0"),
        (["--bias-tail-tolerance", "2"], r"--bias-tail-tolerance 2.0 is outside"),
    ],
)
def test_bad_evaluate_numbers_exit_2(args, message, trained_run: Path, capsys) -> None:
    from hybrid_agents import evaluate

    assert evaluate.main(["--checkpoint", str(trained_run), *args]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_evaluate_never_overwrites_a_checkpoint(trained_run: Path, tmp_path: Path, capsys) -> None:
    import shutil

    from hybrid_agents import evaluate

    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    best = run / "checkpoints" / "best.pt"
    before = best.read_bytes()
    code = evaluate.main(
        [
            "--checkpoint",
            str(run / "checkpoints" / "last.pt"),
            "--num-trials",
            "1",
            "--output",
            str(best),
        ]
    )
    assert code == 2 and "not an evaluation report of ours" in capsys.readouterr().err
    assert best.read_bytes() == before
