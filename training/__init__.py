"""Tools: training Stable-Baselines3 residual agents."""
