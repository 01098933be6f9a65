"""Swarm mechanics: formation references, the LQR-I controllers, contact and metrics, and the
batched simulator. Depends on the physics layer only; knows nothing of PettingZoo or SB3."""
