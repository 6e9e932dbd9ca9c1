"""Frame strips of trained policies: one deterministic episode per arm and task, rendered headless.

Each finished trial's last checkpoint is evaluated for one episode with video on (the same
recording path as `hybrid_agents.evaluate --video`); evenly spaced frames of that episode are
laid side by side, a row per arm, one figure per task (`trajectory_{task}.png`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hybrid_agents.experiments.grids import Experiment
from hybrid_agents.experiments.trials import Trial

FRAMES_PER_STRIP = 6


def episode_frames(trial: Trial, folder: Path) -> list[np.ndarray]:
    """Record one evaluation episode of the trial's last checkpoint; returns its frames."""
    import imageio.v2 as imageio

    from hybrid_agents.evaluate import EvaluateConfig, run_evaluation

    video_dir = folder / "videos" / trial.trial_id
    videos = sorted(video_dir.glob("*.mp4"))
    if not videos:
        run_evaluation(
            EvaluateConfig(
                checkpoint=str(trial.run_dir / "checkpoints" / "last.pt"), num_trials=1,
                video=True, video_dir=str(video_dir),
                output=str(folder / "videos" / f"{trial.trial_id}.json"),
            )
        )  # fmt: skip
        videos = sorted(video_dir.glob("*.mp4"))
    return [np.asarray(frame) for frame in imageio.mimread(videos[0], memtest=False)]


def strip(frames: list[np.ndarray], count: int = FRAMES_PER_STRIP) -> np.ndarray:
    """`count` evenly spaced frames (first and last included) side by side."""
    index = np.linspace(0, len(frames) - 1, min(count, len(frames))).round().astype(int)
    return np.concatenate([frames[i] for i in index], axis=1)


def draw_strips(experiment: Experiment, trials: list[Trial], folder: Path) -> list[Path]:
    import matplotlib.pyplot as plt

    written = []
    for task in experiment.tasks:
        rows = [t for t in trials if t.env_id == task and t.done()]
        if not rows:
            continue
        fig, axes = plt.subplots(len(rows), 1, figsize=(12, 2.2 * len(rows)), squeeze=False)
        for ax, trial in zip(axes[:, 0], rows, strict=True):
            ax.imshow(strip(episode_frames(trial, folder)))
            ax.set_axis_off()
            ax.set_title(
                f"{trial.robot or trial.env_id} ({trial.algorithm}, seed {trial.seed})", fontsize=9
            )
        fig.tight_layout()
        path = folder / f"trajectory_{task.split(':')[-1]}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
