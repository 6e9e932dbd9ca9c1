"""The two commands: documented flags, clear errors, result files."""

from __future__ import annotations

import ast
import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_agents import algorithms, evaluate, train
from hybrid_agents.training import config

ROOT = Path(__file__).resolve().parents[2]


def field_docstrings(cls: type) -> dict[str, str]:
    """Attribute docstrings of a dataclass, read from its source."""
    body = ast.parse(inspect.getsource(cls)).body[0].body
    docs = {}
    for node, following in zip(body, body[1:] + [None], strict=True):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            doc = (
                following.value.value
                if isinstance(following, ast.Expr) and isinstance(following.value, ast.Constant)
                else None
            )
            docs[node.target.id] = doc
    return docs


@pytest.mark.parametrize(
    "cls", [config.TrainConfig, algorithms.AlgorithmConfig, evaluate.EvaluateConfig]
)
def test_every_flag_is_documented(cls: type) -> None:
    undocumented = [name for name, doc in field_docstrings(cls).items() if not doc]
    assert not undocumented


def test_train_help_lists_flags_with_their_docstrings() -> None:
    env = {**os.environ, "COLUMNS": "250", "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-m", "hybrid_agents.train", "--help"],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=True,
    ).stdout
    text = " ".join(out.split())
    for flag in (
        "--env-id",
        "--robot",
        "--object-split",
        "--env-kwargs",
        "--algorithm",
        "--total-env-steps",
        "--num-envs",
        "--seed",
        "--device",
        "--run-dir",
        "--algo.gamma",
        "--algo.policy-delay",
    ):
        assert flag in out, flag
    for doc in list(field_docstrings(config.TrainConfig).values()) + list(
        field_docstrings(algorithms.AlgorithmConfig).values()
    ):
        assert " ".join(doc.split()[:3]) in text, doc


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--env-id", "HybridToyReech-v0"], "Did you mean: HybridToyReach-v0"),
        (["--algorithm", "td4"], "known algorithms: adsac, ddpg, hyacc, hybrid_sac, hybrid_td3"),
        # Read before the task's defaults are built (hybrid_agents/training/presets.py).
        (["--preset", "paper"], "--preset 'paper' is not one of task, none"),
        (["--env-kwargs", "[1, 2]"], "must be a JSON object"),
        (["--env-kwargs", "{bad"], "is not valid JSON"),
    ],
)
def test_train_bad_input_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str], message: str
) -> None:
    run_dir = tmp_path / "run"
    code = train.main(["--env-id", "HybridToyReach-v0", "--run-dir", str(run_dir), *args])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not run_dir.exists()


def test_evaluate_writes_json_and_ignores_a_split_the_env_lacks(
    trained_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    output = tmp_path / "result.json"
    with pytest.warns(UserWarning, match="takes no object_split"):
        code = evaluate.main(
            [
                "--checkpoint",
                str(trained_run / "checkpoints" / "best.pt"),
                "--num-trials",
                "5",
                "--object-split",
                "unseen",
                "--output",
                str(output),
                "--num-envs",
                "2",
            ]
        )
    assert code == 0
    report = json.loads(output.read_text())
    assert report["num_episodes"] == 5 and len(report["episodes"]) == 5
    assert report["object_split"] is None and report["algorithm"] == "hybrid_td3"
    low, high = report["success_ci95"]
    assert 0.0 <= low <= report["success_rate"] <= high <= 1.0
    assert {
        "estimation_bias",
        "estimation_bias_mean_critic",
        "estimation_bias_critic1",
        "estimation_bias_critic2",
        "bias_pairs",
    } <= set(report["bias"])
    assert "wrote" in capsys.readouterr().out


def test_evaluate_video(trained_run: Path, tmp_path: Path) -> None:
    report = evaluate.run_evaluation(
        evaluate.EvaluateConfig(
            checkpoint=str(trained_run), num_trials=2, video=True, output=str(tmp_path / "r.json")
        )
    )
    videos = sorted(Path(report["video_dir"]).glob("*.mp4"))
    assert len(videos) == 2 and all(v.stat().st_size > 0 for v in videos)
