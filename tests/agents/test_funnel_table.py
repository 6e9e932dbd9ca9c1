"""benchmarks/funnel_table.py: window means of a run's logged funnel, and bad input refused."""

import csv

import pytest

from .helpers import load_benchmark


def _write_metrics(run, rows) -> None:
    run.mkdir()
    with open(run / "metrics.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["step", "name", "value", "wall_time"])
        for step, name, value in rows:
            writer.writerow([step, name, value, 0.0])


def test_cells_are_window_means_per_stage(tmp_path) -> None:
    funnel = load_benchmark("funnel_table")
    _write_metrics(
        tmp_path / "a",
        [
            (10, "train/funnel/attached", 0.2),
            (20, "train/funnel/attached", 0.4),
            (30, "train/funnel/attached", 0.9),
            (30, "train/success_rate", 0.5),
            (30, "eval/funnel/attached", 1.0),
        ],
    )
    args = funnel.Args(runs=(tmp_path / "a",), window=20, stages=("attached", "success"))
    lines = funnel.table(args)
    assert lines[0] == "| run | stage | 20 | 40 |"  # the windows' ends
    assert lines[2].endswith("| attached | 0.30 | 0.90 |")
    assert lines[3].endswith("| success |  | 0.50 |")  # nothing logged in the first window
    args = funnel.Args(runs=(tmp_path / "a",), source="eval", window=40, stages=("attached",))
    assert funnel.table(args)[2].endswith("| attached | 1.00 |")


def test_term_rows_follow_the_stages(tmp_path) -> None:
    funnel = load_benchmark("funnel_table")
    _write_metrics(
        tmp_path / "a",
        [
            (10, "train/funnel/approached", 0.1),
            (10, "train/reward_terms/collision", 2.0),
            (20, "train/reward_terms/collision", 4.0),
            (20, "eval/reward_terms/collision", 9.0),
        ],
    )
    args = funnel.Args(
        runs=(tmp_path / "a",), window=20, stages=("approached",), terms=("collision",)
    )
    lines = funnel.table(args)
    assert lines[2].endswith("| approached | 0.10 |")
    assert lines[3].endswith("| collision (sum) | 3.00 |")  # train rows only, window mean


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("source", "test", "--source 'test' is not one of train, eval"),
        ("stages", ("lifted",), "unknown stage\\(s\\) \\['lifted'\\]"),
        ("window", 0, "--window must be >= 1, got 0"),
        ("terms", ("speed",), "unknown reward term\\(s\\) \\['speed'\\]; allowed: approach"),
    ],
)
def test_bad_input_is_refused_by_name(tmp_path, field, value, message) -> None:
    funnel = load_benchmark("funnel_table")
    _write_metrics(tmp_path / "a", [])
    args = funnel.Args(runs=(tmp_path / "a",), **{field: value})
    with pytest.raises(SystemExit, match=message):
        funnel.check(args)
    with pytest.raises(SystemExit, match="no metrics.csv in"):
        funnel.check(funnel.Args(runs=(tmp_path / "missing",)))
