"""The training loops and what they share: configuration, replay buffer, observation
normaliser, checkpoints, metric logging and evaluation rollouts."""
