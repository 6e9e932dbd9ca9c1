"""The run's float32 matmul precision holds while it trains and is put back afterwards."""

from __future__ import annotations

import pytest
import torch

from hybrid_agents.algorithms.hybrid_td3 import HybridTD3
from hybrid_agents.training.config import matmul_precision
from hybrid_agents.training.off_policy import train

from .helpers import tiny_config


@pytest.mark.parametrize("precision", ["medium", "highest"])
def test_run_trains_at_its_precision_and_restores_the_global_one(
    tmp_path, monkeypatch, precision
) -> None:
    seen: list[str] = []
    original = HybridTD3.update

    def spy(self, batch):
        seen.append(torch.get_float32_matmul_precision())
        return original(self, batch)

    monkeypatch.setattr(HybridTD3, "update", spy)
    with matmul_precision("high"):  # neither value under test, so a leak would show
        train(tiny_config(tmp_path / precision, matmul_precision=precision))
        assert torch.get_float32_matmul_precision() == "high"
    assert seen and set(seen) == {precision}


def test_precision_is_restored_when_the_block_raises() -> None:
    before = torch.get_float32_matmul_precision()
    with pytest.raises(RuntimeError), matmul_precision("medium"):
        raise RuntimeError("boom")
    assert torch.get_float32_matmul_precision() == before
