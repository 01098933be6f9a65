"""Policies for evaluation: observations of all drones in, normalised actions out.

One interface, :class:`Policy`, covers the paper's LQR-I (:class:`LQRIPolicy` with the
``"paper"`` law), the tracking LQR-I (the ``"tracking"`` law) and any trained
Stable-Baselines3 model (:class:`SB3Policy`). A policy names the task its actions are meant
for (:meth:`Policy.task_config`: action mode, LQR-I law underneath, action repeat, action
scales); the evaluator builds a :class:`~swarm_env.rl.task.LandingTask` of it, holds each
action for ``action_repeat`` control steps and maps it to simulator input exactly as the
task does in training (:meth:`~swarm_env.rl.task.LandingTask.simulator_inputs`).

A spec string names a policy: ``lqri-paper``, a model directory, an exported ``.onnx`` file,
``pretrained:NAME`` (:func:`baselines.policy_specs.resolve_policy`, which builds the policies of
this module and of :mod:`baselines.onnx_policy` and :mod:`baselines.rllib_policy`).

Loading a model directory unpickles ``model.zip`` and ``vecnormalize.pkl``: load only
directories you trust.
"""

from __future__ import annotations

import abc
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from baselines.model_files import (
    ALGOS,
    CONFIG_KEYS,
    check_model_file,
    load_model,
    load_vecnormalize,
    read_model_config,
)
from swarm_env import validation as v
from swarm_env.errors import ConfigError
from swarm_env.rl.actions import N_ACTIONS, ActionConfig
from swarm_env.rl.observations import OBS_DIM
from swarm_env.rl.task import TaskConfig
from swarm_env.swarm.lqri import LAWS
from swarm_env.swarm.recovery import CLEARANCES, information_class
from swarm_env.swarm.scenario import ScenarioConfig, make_scenario

__all__ = [
    "ALGOS",
    "CLEARANCE_SUFFIXES",
    "CONFIG_KEYS",
    "LQRI_SPECS",
    "LQRIPolicy",
    "Policy",
    "SB3Policy",
    "check_model_file",
    "load_model",
    "load_vecnormalize",
    "lqri_spec",
    "read_model_config",
    "recorded_airframe",
]

#: Spec strings of the LQR-I baselines, by law.
LQRI_SPECS = {"lqri-paper": "paper", "lqri-tracking": "tracking"}
#: The suffixes of an LQR-I spec that select the recovery procedure's clearance mode
#: (``lqri-tracking+lull``): the evaluation flies the scenario with ``[recovery]`` on and that
#: ``clearance`` (:mod:`swarm_env.swarm.recovery`); ``summary.json`` says the information it uses.
CLEARANCE_SUFFIXES = {"+schedule": "schedule", "+lull": "lull", "+oracle": "oracle"}


def lqri_spec(spec: str) -> tuple[str, str | None] | None:
    """``(law, clearance)`` of an LQR-I spec with or without a clearance suffix, else None.

    ``"lqri-tracking+lull"`` gives ``("tracking", "lull")``, ``"lqri-paper"`` ``("paper", None)``.
    """
    base, plus, suffix = spec.partition("+")
    if base not in LQRI_SPECS:
        return None
    if not plus:
        return LQRI_SPECS[base], None
    clearance = CLEARANCE_SUFFIXES.get(plus + suffix)
    if clearance is None:
        raise ValueError(
            f"policy {spec!r}: expected a clearance suffix one of {list(CLEARANCE_SUFFIXES)}, got {plus + suffix!r}"
        )
    return LQRI_SPECS[base], clearance


class Policy(abc.ABC):
    """Maps the observations of all drones of many worlds to their normalised actions.

    Attributes:
        name: how tables, files and figures name the policy.
        action_mode: how actions become simulator input, one of ``ACTION_MODES``
            (``"residual"``, ``"setpoint"``, ``"direct"``).
        baseline: the LQR-I law under the residual modes, ``"paper"`` or ``"tracking"``.
        action_repeat: control steps each action is held for, >= 1.
        needs_observations: False when :meth:`act` ignores its input; the evaluator then
            skips computing observations, passes a zero array and may call the policy from
            several threads at once (such a policy must keep no per-world state).
        actions: the action scales the policy was trained with.
        lqri_q_diagonal: the LQR-I design's Q diagonal under the policy's actions, when it
            is not the scenario's (see :class:`~swarm_env.rl.task.TaskConfig`); ``None``: the scenario's.
        airframe: the airframe the policy was trained on (its ``config.json``'s ``airframe``): its
            drones are that airframe on every scenario; ``None`` (the LQR-I baselines, and models
            that record none): the scenario's.
    """

    lqri_q_diagonal: tuple[float, ...] | None = None
    airframe: str | None = None
    name: str
    action_mode: str
    baseline: str
    action_repeat: int
    needs_observations: bool
    actions: ActionConfig

    def reset(self, n_worlds: int) -> None:  # noqa: B027 - most policies keep no state
        """Start new episodes in ``n_worlds`` worlds (clears any per-episode state)."""

    def task_config(self, scenario: ScenarioConfig | str) -> TaskConfig:
        """The task this policy's actions are meant for, on ``scenario``."""
        return TaskConfig(
            scenario=scenario,  # type: ignore[arg-type]
            action_mode=self.action_mode,  # type: ignore[arg-type]
            baseline=self.baseline,  # type: ignore[arg-type]
            action_repeat=int(self.action_repeat),
            actions=self.actions,
            lqri_q_diagonal=self.lqri_q_diagonal,
            airframe=self.airframe,
        )

    @abc.abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Actions for every drone.

        Args:
            obs: (W, N, 37) float32 observations (see ``swarm_env.rl.observations``).

        Returns:
            (W, N, 4) float32 normalised actions in [-1, 1].
        """

    def describe(self) -> dict[str, Any]:
        """What the policy is, for ``summary.json``: kind, action mode, law, action repeat."""
        info = {
            "kind": type(self).__name__,
            "action_mode": self.action_mode,
            "baseline": self.baseline,
            "action_repeat": self.action_repeat,
        }
        if self.lqri_q_diagonal is not None:
            info["lqri_q_diagonal"] = list(self.lqri_q_diagonal)
        if self.airframe is not None:
            info["airframe"] = self.airframe
        return info

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


class LQRIPolicy(Policy):
    """An LQR-I baseline: the zero residual over the ``law``'s command.

    Args:
        law: ``"paper"`` (eq. 13, absolute-state feedback) or ``"tracking"``.
        name: display name; default ``lqri-<law>`` (with ``+<clearance>``).
        clearance: fly the scenario's recovery procedure with this clearance mode (``"schedule"``,
            ``"lull"``: cleared by the deck-history predictor's quiescent period, ``"oracle"``: by the
            true future deck), turning recovery on; ``None``: the scenario as it is.

    Raises:
        ConfigError: for an unknown law or clearance mode.
    """

    def __init__(self, law: str = "paper", *, name: str | None = None, clearance: str | None = None) -> None:
        self.baseline = v.one_of("law", law, LAWS)
        self.clearance = None if clearance is None else v.one_of("clearance", clearance, CLEARANCES)
        default = f"lqri-{self.baseline}" + ("" if clearance is None else f"+{clearance}")
        self.name = default if name is None else str(name)
        self.action_mode = "residual"
        self.action_repeat = 1
        self.needs_observations = False
        self.actions = ActionConfig()
        self._zeros = np.zeros((0, 0, N_ACTIONS), dtype=np.float32)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """(W, N, 4) zeros: the LQR-I command alone (read-only, shared between calls)."""
        shape = (*np.shape(obs)[:2], N_ACTIONS)
        if self._zeros.shape != shape:
            self._zeros = np.zeros(shape, dtype=np.float32)
            self._zeros.setflags(write=False)
        return self._zeros

    def task_config(self, scenario: ScenarioConfig | str) -> TaskConfig:
        """See :meth:`Policy.task_config`; with a clearance mode, the scenario's recovery on in that mode."""
        if self.clearance is not None:
            sc = make_scenario(scenario)
            scenario = sc.replace(recovery=dataclasses.replace(sc.recovery, enabled=True, clearance=self.clearance))
        return super().task_config(scenario)

    def describe(self) -> dict[str, Any]:
        """See :meth:`Policy.describe`; with a clearance mode, it and its information class."""
        info = {**super().describe(), "kind": "lqri"}
        if self.clearance is not None:
            info["clearance"] = self.clearance
            info["information"] = information_class(self.clearance)
        return info


class SB3Policy(Policy):
    """A trained Stable-Baselines3 model, one shared policy for every drone.

    The directory holds

    * ``model.zip``: the model, saved with ``model.save()``;
    * ``config.json``: at least ``{"algo": "ppo" | "sac", "scenario": str,
      "action_mode": str, "baseline": str, "action_repeat": int}``, optionally
      ``"actions"``: the :class:`~swarm_env.rl.actions.ActionConfig` fields it was trained
      with (default scales otherwise); other keys are kept in :attr:`config`;
    * optionally ``vecnormalize.pkl``: an SB3 ``VecNormalize`` saved with ``.save()``,
      whose observation statistics are applied before the model.

    Actions are ``model.predict(obs, deterministic=True)`` on the (W * N, 37) observations.

    Args:
        directory: the model directory.
        name: display name; default the directory as given.

    Raises:
        FileNotFoundError: if the directory, ``model.zip`` or ``config.json`` is missing.
        ConfigError: naming the file and what is wrong: a file where the directory should be,
            a directory where a file should be, a ``config.json`` that is not JSON, lacks a key
            or has an invalid value, a ``model.zip`` that is not a model (truncated...) or not
            of the algorithm ``config.json`` names, a ``vecnormalize.pkl`` that cannot be read,
            or a model whose observation or action space is not the landing task's.
    """

    def __init__(self, directory: str | Path, *, name: str | None = None) -> None:
        path = Path(directory)
        self.directory = path
        self.name = str(directory) if name is None else str(name)
        if path.exists() and not path.is_dir():
            raise ConfigError(f"model directory: expected a directory, got the file {str(path)!r}")
        if not path.is_dir():
            raise FileNotFoundError(f"model directory: expected a directory, got {str(path)!r} (not found)")
        for required in ("model.zip", "config.json"):
            if (path / required).is_dir():
                raise ConfigError(f"model directory {str(path)!r}: expected a file {required}, got a directory")
            if not (path / required).is_file():
                raise FileNotFoundError(f"model directory {str(path)!r}: expected a file {required}, found none")
        self.config = read_model_config(path / "config.json")
        self.algo = self.config["algo"]
        self.trained_scenario = self.config["scenario"]
        task = _trained_task(path / "config.json", self.config)
        self.trained_task = task
        self.action_mode = task.action_mode.value
        self.baseline = task.baseline.value
        self.action_repeat = task.action_repeat
        self.actions = task.actions
        self.lqri_q_diagonal = task.lqri_q_diagonal
        self.airframe = recorded_airframe(self.config)
        self.needs_observations = True
        self.model = load_model(self.algo, path / "model.zip")
        self.vecnormalize = load_vecnormalize(path / "vecnormalize.pkl")
        if self.vecnormalize is not None:
            self.vecnormalize.training = False  # evaluation: freeze the running statistics

    def act(self, obs: np.ndarray) -> np.ndarray:
        """See :meth:`Policy.act`."""
        arr = np.asarray(obs, dtype=np.float32)
        if arr.ndim != 3 or arr.shape[2] != OBS_DIM:
            raise ValueError(f"obs: expected shape (W, N, {OBS_DIM}), got {arr.shape}")
        flat = arr.reshape(-1, OBS_DIM)
        if self.vecnormalize is not None:
            flat = np.asarray(self.vecnormalize.normalize_obs(flat), dtype=np.float32)
        actions, _ = self.model.predict(flat, deterministic=True)
        return np.asarray(actions, dtype=np.float32).reshape(*arr.shape[:2], N_ACTIONS)

    def describe(self) -> dict[str, Any]:
        """See :meth:`Policy.describe`; adds the algorithm, the training scenario and the directory."""
        return {
            **super().describe(),
            "kind": "sb3",
            "algo": self.algo,
            "trained_scenario": self.trained_scenario,
            "directory": str(self.directory),
            "vecnormalize": self.vecnormalize is not None,
        }


def recorded_airframe(config: dict[str, Any]) -> str | None:
    """The airframe a trained policy's ``config.json`` (or ONNX sidecar) records, checked already by
    :meth:`TaskConfig.from_dict`; ``None`` for one written before airframes were recorded."""
    name = config.get("airframe")
    return name if isinstance(name, str) else None


def _trained_task(path: Path, config: dict[str, Any]) -> TaskConfig:
    """The task a model was trained for, from its ``config.json``: action mode, law, repeat, scales
    (on the paper scenario: the training scenario, perhaps a file elsewhere, is not needed)."""
    try:
        return TaskConfig.from_dict(config, scenario="paper")
    except (ConfigError, TypeError) as exc:
        raise ConfigError(f"{path}: {exc}") from None
