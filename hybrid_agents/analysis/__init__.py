"""Reading runs: the estimation-bias theory, plots of a run, and episode summaries (stage
funnel, reward terms, success per category)."""
