"""Physics layer: the quadcopter model and the deck. Pure functions of arrays; no RL."""
