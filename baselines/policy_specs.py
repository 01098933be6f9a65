"""Policy specs: the strings that name a policy, in the Python API and on the command line alike.

:func:`resolve_policy` takes

* ``lqri-paper``, ``lqri-tracking``: the LQR-I baselines (zero residual); with a suffix ``+schedule``,
  ``+lull`` or ``+oracle`` (``lqri-tracking+lull``) they fly the scenario's recovery procedure with
  that clearance mode (recovery turned on; :mod:`swarm_env.swarm.recovery`), and ``summary.json``
  states the information each uses (``"schedule"``, ``"deck history"``, ``"oracle"``);
* the path of a directory holding a trained model (:class:`~baselines.policies.SB3Policy`, or
  :class:`~baselines.rllib_policy.RLlibPolicy` when its ``config.json`` says ``"algo": "rllib-ppo"``);
* the path of a ``.onnx`` file written by ``swarm-land export`` (:class:`~baselines.onnx_policy.ONNXPolicy`);
* ``PREFIX:NAME`` for a prefix that an installed package registers: ``pretrained:NAME``, the
  models shipped with the training package (:mod:`training.pretrained`).

The prefixes are a registry that the tools layer fills, so that ``baselines`` resolves
``pretrained:paper`` without importing ``training``: a package declares its resolver in the
:data:`ENTRY_POINT_GROUP` entry-point group of its metadata (``pyproject.toml``:
``[project.entry-points."swarm_landing.policy_specs"] pretrained = "training.pretrained:resolve_pretrained"``),
which is loaded the first time a spec with that prefix comes; :func:`register_prefix` adds one at
run time. A resolver takes the whole spec and returns the policy, named by the spec.

Loading a model directory unpickles ``model.zip`` and ``vecnormalize.pkl``: load only
directories you trust.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable
from pathlib import Path

from baselines.onnx_policy import ONNXPolicy
from baselines.policies import LQRI_SPECS, LQRIPolicy, Policy, SB3Policy, lqri_spec
from baselines.rllib_policy import RLlibPolicy, is_rllib_dir
from swarm_env.errors import ConfigError

__all__ = [
    "ENTRY_POINT_GROUP", "PRETRAINED_PREFIX", "PolicyResolver", "load_policy_dir", "prefixes", "register_prefix",
    "resolve_policy",
]  # fmt: skip

#: The entry-point group of the spec prefixes (entry-point name: the prefix without its colon).
ENTRY_POINT_GROUP = "swarm_landing.policy_specs"
#: The prefix of the models shipped with the training package (resolved there).
PRETRAINED_PREFIX = "pretrained:"
#: What a registered prefix resolves with: the whole spec in, the policy (named by the spec) out.
PolicyResolver = Callable[[str], Policy]

_registered: dict[str, PolicyResolver] = {}


def register_prefix(prefix: str, resolver: PolicyResolver) -> None:
    """Resolve specs ``prefix:...`` with ``resolver`` (replacing an entry point of that name).

    Raises:
        ValueError: for a prefix that is not a name of two or more characters (``C:`` is a drive).
    """
    if not (isinstance(prefix, str) and len(prefix) > 1 and prefix.isidentifier()):
        raise ValueError(f"prefix: expected a name of two or more letters, digits or '_', got {prefix!r}")
    _registered[prefix] = resolver


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def prefixes() -> tuple[str, ...]:
    """The spec prefixes known here: those registered and those installed packages declare, sorted."""
    return tuple(sorted({*_registered, *_entry_points()}))


def _resolver(prefix: str) -> PolicyResolver | None:
    if prefix not in _registered:
        ep = _entry_points().get(prefix)
        if ep is None:
            return None
        _registered[prefix] = ep.load()
    return _registered[prefix]


def _prefix_of(spec: str) -> str | None:
    """The prefix of ``PREFIX:NAME`` (a name of two or more characters), else None."""
    prefix, sep, _ = spec.partition(":")
    return prefix if sep and len(prefix) > 1 and prefix.isidentifier() else None


def resolve_policy(spec: str) -> Policy:
    """The policy a spec names (see the module docstring for the forms).

    Returns:
        The policy, named ``spec``.

    Raises:
        ValueError: for a spec of none of these forms (the message lists them and the known
            prefixes), an unknown name after a prefix (its resolver's message), a missing
            path or an invalid model directory or file.
    """
    if not isinstance(spec, str) or not spec:
        raise ValueError(f"policy: expected a non-empty string, got {spec!r}")
    lqri = lqri_spec(spec)
    if lqri is not None:
        return LQRIPolicy(lqri[0], name=spec, clearance=lqri[1])
    prefix = _prefix_of(spec)
    if prefix is not None:
        resolver = _resolver(prefix)
        if resolver is not None:
            return resolver(spec)
        if prefix == PRETRAINED_PREFIX[:-1] or not Path(spec).exists():
            known = ", ".join(f"{p}:NAME" for p in prefixes()) or "none"
            raise ValueError(
                f"policy {spec!r}: expected a spec prefix one of {known} (packages register theirs in the "
                f"{ENTRY_POINT_GROUP!r} entry points: reinstall swarm-landing if pretrained: is missing); "
                f"got {prefix + ':'!r}"
            )
    if spec.lower().endswith(".onnx"):
        try:
            return ONNXPolicy(spec, name=spec)
        except (FileNotFoundError, ConfigError) as exc:
            raise ValueError(f"policy {spec!r}: {exc}") from None
    return load_policy_dir(Path(spec), name=spec)


def load_policy_dir(directory: Path, *, name: str) -> Policy:
    """The trained policy in ``directory``, named ``name``: an :class:`SB3Policy`, or a
    :class:`~baselines.rllib_policy.RLlibPolicy` when its ``config.json`` says ``"algo": "rllib-ppo"``.

    Raises:
        ValueError: naming the directory and what is wrong (missing, not a directory, a file
            missing or unreadable).
    """
    if not directory.exists():
        raise ValueError(
            f"policy: expected {', '.join(LQRI_SPECS)}, pretrained:NAME or a model directory; "
            f"got {name!r}, which is none of these (no such file or directory)"
        )
    if not directory.is_dir():
        raise ValueError(f"policy {name!r}: expected a model directory, got the file {str(directory)!r}")
    try:
        if is_rllib_dir(directory):
            return RLlibPolicy(directory, name=name)
        return SB3Policy(directory, name=name)
    except (FileNotFoundError, ConfigError) as exc:
        raise ValueError(f"policy {name!r}: {exc}") from None
