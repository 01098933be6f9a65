"""A policy exported to ONNX (``swarm-land export``), evaluated with onnxruntime: no torch needed.

An exported policy is two files:

* ``NAME.onnx``: the network with the observation normalisation inside the graph; input
  ``obs``, the raw (B, 37) float32 observations (B any batch size), output ``action``, the
  (B, 4) float32 deterministic action in [-1, 1] (what Stable-Baselines3's
  ``predict(deterministic=True)`` returns for the same observations);
* ``NAME.onnx.json`` (:func:`sidecar_path`), the sidecar: the training task under the keys of
  a model directory's ``config.json`` (``scenario``, ``action_mode``, ``baseline``,
  ``action_repeat``, ``rewards``, ``actions``: :meth:`~swarm_env.rl.task.TaskConfig.to_dict`),
  the algorithm, what was exported (``source``), the model file's SHA-256 (``onnx_sha256``: a
  sidecar beside another model is refused) and the SHA-256 of every other field
  (``sidecar_sha256``, :func:`with_checksum`: a sidecar edited after export, its ``action_repeat``
  or action scales say, is refused rather than used with a network trained on other ones).

:class:`ONNXPolicy` is a :class:`~baselines.policies.Policy`: the evaluator holds each action
for the task's ``action_repeat`` control steps and maps it with the task's scales, as for the
model it came from. onnxruntime is the ``onnx`` extra: ``pip install -e '.[onnx]'``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from baselines.model_files import CONFIG_KEYS
from baselines.policies import Policy, recorded_airframe
from swarm_env.errors import ConfigError
from swarm_env.rl.actions import N_ACTIONS
from swarm_env.rl.observations import OBS_DIM
from swarm_env.rl.task import TaskConfig

__all__ = [
    "INPUT_NAME",
    "ONNX_SUFFIX",
    "OUTPUT_NAME",
    "SIDECAR_CHECKSUM",
    "SIDECAR_FORMAT",
    "SIDECAR_KIND",
    "ONNXPolicy",
    "file_sha256",
    "onnxruntime_session",
    "sidecar_path",
    "sidecar_sha256",
    "with_checksum",
]

#: The graph's input (raw observations) and output (actions).
INPUT_NAME, OUTPUT_NAME = "obs", "action"
#: What a policy spec ends with to name an exported policy.
ONNX_SUFFIX = ".onnx"
#: The sidecar's ``kind`` and ``format`` (2: with ``sidecar_sha256``).
SIDECAR_KIND, SIDECAR_FORMAT = "swarm-landing onnx policy", 2
#: The sidecar's key holding the SHA-256 of its other fields.
SIDECAR_CHECKSUM = "sidecar_sha256"
_INSTALL = "pip install -e '.[onnx]'"


def sidecar_path(model: str | Path) -> Path:
    """The sidecar of an exported model: ``policy.onnx`` -> ``policy.onnx.json``."""
    path = Path(model)
    return path.with_name(path.name + ".json")


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes, hex."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def sidecar_sha256(data: dict[str, Any]) -> str:
    """The SHA-256 of a sidecar's fields but :data:`SIDECAR_CHECKSUM` (canonical JSON: sorted keys, no spaces)."""
    from baselines.io import json_safe

    fields = {k: val for k, val in data.items() if k != SIDECAR_CHECKSUM}
    text = json.dumps(json_safe(fields), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def with_checksum(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with :data:`SIDECAR_CHECKSUM`: the SHA-256 of its other fields (the task, the model's hash...)."""
    return {**data, SIDECAR_CHECKSUM: sidecar_sha256(data)}


def onnxruntime_session(path: Path, *, threads: int = 1, model_bytes: bytes | None = None) -> Any:
    """An onnxruntime CPU inference session of the model ``path``.

    Args:
        path: the ``.onnx`` file (named in errors).
        threads: intra-op threads (the networks are small: one is quickest on a shared machine).
        model_bytes: the model itself, when it comes from elsewhere than ``path`` (a Ray worker
            rebuilding a policy from its pickled bytes).

    Raises:
        ConfigError: without onnxruntime (saying how to install it), or for a file it cannot load.
    """
    try:
        import onnxruntime as ort
    except ImportError:
        raise ConfigError(f"{path}: evaluating an ONNX policy needs onnxruntime: {_INSTALL}") from None
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.log_severity_level = 3  # errors only
    try:
        source = str(path) if model_bytes is None else model_bytes
        return ort.InferenceSession(source, sess_options=options, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own types for a corrupt or foreign file: name the file
        raise ConfigError(f"{path}: could not load the ONNX model: {type(exc).__name__}: {exc}") from None


def _read_sidecar(path: Path, model: Path) -> dict[str, Any]:
    if not path.is_file():
        raise FileNotFoundError(
            f"{model}: expected its sidecar {path.name} beside it (swarm-land export writes both), found none"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: expected JSON, got a parse error: {exc}") from None
    if not isinstance(data, dict) or data.get("kind") != SIDECAR_KIND:
        raise ConfigError(
            f"{path}: expected the sidecar of an exported policy (kind {SIDECAR_KIND!r}), got another file"
        )
    if data.get("format") != SIDECAR_FORMAT:
        older = (
            " (written before sidecars carried a checksum: export the policy again)" if data.get("format") == 1 else ""
        )
        raise ConfigError(f"{path}: expected sidecar format {SIDECAR_FORMAT}, got {data.get('format')!r}{older}")
    keys = [*CONFIG_KEYS, "onnx_sha256", SIDECAR_CHECKSUM]
    missing = [k for k in keys if k not in data]
    if missing:
        raise ConfigError(f"{path}: expected keys {keys}, missing {missing}")
    return data


def _check_sidecar_checksum(path: Path, data: dict[str, Any]) -> None:
    if data[SIDECAR_CHECKSUM] != sidecar_sha256(data):
        raise ConfigError(
            f"{path}: its fields were edited after export ({SIDECAR_CHECKSUM} does not match them; the network was "
            "trained on the task recorded at export); export the policy again"
        )


class ONNXPolicy(Policy):
    """An exported policy (see the module doc), one shared network for every drone.

    Actions are the graph's output on the (W * N, 37) observations.

    Args:
        path: the ``.onnx`` file; its sidecar ``<path>.json`` must be beside it.
        name: display name; default the path as given.

    Raises:
        FileNotFoundError: if the model or its sidecar is missing.
        ConfigError: naming the file: a sidecar that is not one, of another model (its SHA-256),
            or with an invalid task; a model onnxruntime cannot load or whose input or output is
            not (batch, 37) -> (batch, 4); onnxruntime not installed.
    """

    def __init__(self, path: str | Path, *, name: str | None = None) -> None:
        model = Path(path)
        self.path = model
        self.name = str(path) if name is None else str(name)
        if model.is_dir():
            raise ConfigError(f"ONNX policy: expected a .onnx file, got the directory {str(model)!r}")
        if not model.is_file():
            raise FileNotFoundError(f"ONNX policy: expected a .onnx file, got {str(model)!r} (not found)")
        side = sidecar_path(model)
        self.config = _read_sidecar(side, model)
        if file_sha256(model) != self.config["onnx_sha256"]:
            raise ConfigError(
                f"{side}: describes another model (its onnx_sha256 is not {model.name}'s); export the policy again"
            )
        _check_sidecar_checksum(side, self.config)
        try:
            task = TaskConfig.from_dict(self.config)
        except (ConfigError, TypeError) as exc:
            raise ConfigError(f"{side}: {exc}") from None
        self.trained_task = task
        self.algo = str(self.config["algo"])
        self.action_mode = task.action_mode.value
        self.baseline = task.baseline.value
        self.action_repeat = task.action_repeat
        self.actions = task.actions
        self.lqri_q_diagonal = task.lqri_q_diagonal
        self.airframe = recorded_airframe(self.config)
        self.needs_observations = True
        self.session = onnxruntime_session(model)
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if [i.name for i in inputs] != [INPUT_NAME] or OUTPUT_NAME not in [o.name for o in outputs]:
            raise ConfigError(
                f"{model}: expected input {INPUT_NAME!r} and output {OUTPUT_NAME!r}, got inputs "
                f"{[i.name for i in inputs]} and outputs {[o.name for o in outputs]}"
            )
        out_shape = next(o.shape for o in outputs if o.name == OUTPUT_NAME)
        if len(inputs[0].shape) != 2 or inputs[0].shape[-1] != OBS_DIM or out_shape[-1:] != [N_ACTIONS]:
            raise ConfigError(
                f"{model}: expected input (batch, {OBS_DIM}) and output (batch, {N_ACTIONS}), "
                f"got {inputs[0].shape} and {out_shape}"
            )

    def __getstate__(self) -> dict[str, Any]:
        # an onnxruntime session does not pickle: the model's bytes travel (to Ray workers) instead
        state = {k: val for k, val in self.__dict__.items() if k != "session"}
        state["model_bytes"] = self.path.read_bytes()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        model_bytes = state.pop("model_bytes")
        self.__dict__.update(state)
        self.session = onnxruntime_session(self.path, model_bytes=model_bytes)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """See :meth:`Policy.act`."""
        arr = np.asarray(obs, dtype=np.float32)
        if arr.ndim != 3 or arr.shape[2] != OBS_DIM:
            raise ValueError(f"obs: expected shape (W, N, {OBS_DIM}), got {arr.shape}")
        flat = np.ascontiguousarray(arr.reshape(-1, OBS_DIM))
        (actions,) = self.session.run([OUTPUT_NAME], {INPUT_NAME: flat})
        return np.asarray(actions, dtype=np.float32).reshape(*arr.shape[:2], N_ACTIONS)

    def describe(self) -> dict[str, Any]:
        """See :meth:`Policy.describe`; adds the algorithm, the training scenario, the file and its source."""
        return {
            **super().describe(),
            "kind": "onnx",
            "algo": self.algo,
            "trained_scenario": self.config["scenario"],
            "path": str(self.path),
            "source": self.config.get("source"),
        }
