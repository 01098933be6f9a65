"""Errors raised by swarm_env for invalid configuration or input."""

from __future__ import annotations

__all__ = ["ConfigError"]


class ConfigError(ValueError):
    """An invalid configuration value: the message names the field, the value and what is allowed."""
