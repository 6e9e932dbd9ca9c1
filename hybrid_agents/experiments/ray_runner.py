"""Run a grid's unfinished trials on Ray Tune: a local cluster by default, or one to join.

Each Tune trial calls `trials.run_trial`, which trains an ordinary run folder and writes its
result.json; Tune only schedules (resources per trial, how many at once) and restarts nothing
by itself. Which trials are finished is read from our folders, not from Tune's state, so a
rerun of the same command resumes the sweep whatever happened to Tune's own files. On a
cluster of several machines `--out` must be storage that every node sees.
"""

from __future__ import annotations

import socket
import sys
import time
from pathlib import Path
from typing import Any

from hybrid_agents.experiments.trials import ExperimentError, Trial, run_trial


def _trainable(params: dict[str, Any]) -> None:
    from ray import tune

    result = run_trial(Trial.from_dict(params["trial"]))
    tune.report({"done": 1, "train_wall_s": result["train_wall_s"]})


def _trial_name(tune_trial) -> str:
    return Trial.from_dict(tune_trial.config["trial"]).trial_id


def check_reachable(address: str | None, timeout_s: float = 5.0) -> None:
    """Fail fast on a host:port nobody answers (Ray itself retries for minutes)."""
    if address is None or address in ("auto", "local"):
        return
    target = address.removeprefix("ray://")
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise ExperimentError(f"--address {address!r} is not 'auto' or host:port")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as err:
        raise ExperimentError(
            f"cannot reach the Ray cluster at --address {address!r}: {err}"
        ) from None


def connect(address: str | None, num_cpus: int | None) -> bool:
    """Start a local Ray cluster (address None) or join one; False if Ray was already up."""
    import ray

    check_reachable(address)
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False)
    if address is None:
        kwargs["num_cpus"] = num_cpus
    try:
        ray.init(address=address, **kwargs)
    except (ConnectionError, RuntimeError, ValueError) as err:
        raise ExperimentError(
            f"cannot reach the Ray cluster at --address {address!r}: {err}"
        ) from None
    return True


class Progress:
    """A line per change: trials done, running, failed, and the time left at the mean pace."""

    def __init__(self, total: int, already_done: int):
        self.total, self.done, self.failed, self.running = total, already_done, 0, 0
        self.started = time.time()
        self.finished_here = 0

    def line(self) -> str:
        elapsed = time.time() - self.started
        left = self.total - self.done - self.failed
        eta = "?"
        if self.finished_here:  # the pace so far, trials in parallel included
            eta = f"{elapsed / self.finished_here * left / 60:.0f} min"
        return (
            f"[experiments] {self.done}/{self.total} done, {self.running} running, "
            f"{self.failed} failed, {elapsed / 60:.1f} min elapsed, ~{eta} left"
        )

    def show(self) -> None:
        print(self.line(), flush=True)  # sys.stdout at call time: Tune pickles callbacks


def _callback(progress: Progress):
    from ray.tune import Callback

    class ProgressCallback(Callback):
        def on_trial_start(self, iteration, trials, trial, **info):
            progress.running += 1
            progress.show()

        def on_trial_complete(self, iteration, trials, trial, **info):
            progress.running -= 1
            progress.done += 1
            progress.finished_here += 1
            progress.show()

        def on_trial_error(self, iteration, trials, trial, **info):
            progress.running -= 1
            progress.failed += 1
            progress.show()

    return ProgressCallback()


def run_on_ray(
    trials: list[Trial],
    name: str,
    out: Path,
    address: str | None = None,
    cpus_per_trial: float = 1.0,
    gpus_per_trial: float | None = None,
    max_concurrent: int | None = None,
    num_cpus: int | None = None,
) -> dict[str, int]:
    """Run every unfinished trial; returns the counts (total, finished before, done, failed).
    A cluster this call started is shut down at the end; one it joined is left running."""
    pending = [t for t in trials if not t.done()]
    counts = {"total": len(trials), "finished_before": len(trials) - len(pending), "failed": 0}
    if not pending:
        return counts | {"done": len(trials)}
    started_ray = connect(address, num_cpus)
    try:
        progress = Progress(len(trials), counts["finished_before"])
        progress.show()
        if gpus_per_trial is None:  # a GPU per trial where the cluster has any
            import ray

            gpus_per_trial = 1.0 if ray.cluster_resources().get("GPU", 0) >= 1 else 0.0
        failed = _fit(pending, name, out, {"cpu": cpus_per_trial, "gpu": gpus_per_trial},
                      max_concurrent, progress)  # fmt: skip
    finally:
        if started_ray:
            import ray

            ray.shutdown()
    return counts | {"done": sum(t.done() for t in trials), "failed": failed}


def _fit(
    pending: list[Trial],
    name: str,
    out: Path,
    resources: dict[str, float],
    max_concurrent: int | None,
    progress: Progress,
) -> int:
    """One Tune run over the pending trials; returns how many failed (each one reported)."""
    from ray import tune

    tuner = tune.Tuner(
        tune.with_resources(_trainable, resources),
        param_space={"trial": tune.grid_search([t.to_dict() for t in pending])},
        tune_config=tune.TuneConfig(
            max_concurrent_trials=max_concurrent or 0,
            trial_name_creator=_trial_name,
            trial_dirname_creator=_trial_name,
        ),
        run_config=tune.RunConfig(
            name=f"{name}-{int(time.time())}",
            storage_path=str((out / "ray").resolve()),
            callbacks=[_callback(progress)],
            verbose=0,
        ),
    )
    failed = [r for r in tuner.fit() if r.error is not None]
    for result in failed:
        trial = Trial.from_dict(result.config["trial"])
        print(f"[experiments] trial {trial.trial_id} failed: {result.error}", file=sys.stderr)
    return len(failed)
