"""benchmarks/episode_probe.py on a tiny toy run: one line per step, with the mode head's
pre-bound logits over their bound, and how the episode ended."""

from hybrid_agents.training.off_policy import train

from .helpers import load_benchmark, tiny_config


def test_probe_prints_each_step_with_the_saturation_of_the_mode_head(tmp_path, capsys) -> None:
    train(tiny_config(tmp_path / "run", max_episode_steps=5))
    probe = load_benchmark("episode_probe")
    probe.main(probe.Args(checkpoint=str(tmp_path / "run"), seed=0))
    lines = capsys.readouterr().out.splitlines()
    steps = [line for line in lines if " mode " in line]
    assert len(steps) == 5 and all(" z/B " in line for line in steps)
    assert len(steps[0].split(" z/B ")[1].split()) == 2  # one value per mode (K = 2)
    assert lines[-1].startswith("ended: ")
