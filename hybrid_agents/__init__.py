"""hybrid_agents: PyTorch RL for hybrid (discrete + continuous) action spaces.

Standalone: it trains any gymnasium env whose action space is a supported hybrid form,
ManiSkill's included. The algorithms live one per file under ``hybrid_agents.algorithms``.
"""

__version__ = "0.1.0"
