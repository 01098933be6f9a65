"""RL interfaces: observations, rewards, action modes and the batched landing task."""
