"""The paper's tables and figures as declared experiments, trained on Ray and aggregated.

`grids` declares each experiment and the budget profiles, `trials` turns a grid into run
folders (train, then the final evaluation on each split), `ray_runner` schedules the unfinished
ones on Ray Tune, `report` and `figures` aggregate what finished. Run with
``python -m hybrid_agents.experiments NAME``.
"""
