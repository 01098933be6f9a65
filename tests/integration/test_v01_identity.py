"""With every realism model off, the v0.1 scenarios replay v0.1 bit for bit.

The golden values are v0.1's own ``metrics.json`` (commit 4497eae) for the paper and rough-sea
scenarios under both LQR-I laws: every touchdown record, to the last bit of its JSON float.

The last bits of a float depend on the OpenBLAS kernel the CPU selects (numpy's and LAPACK's
products): v0.1's values were computed with the SkylakeX kernels. On another kernel the LQR-I
design (``control.dlqr``) differs by ~1e-11, and ninety seconds of flight carry that into the
touchdown records. So the replay runs on the gains v0.1 computed (``tests/data/v01_gains.json``)
and checks the records bit for bit under ``OPENBLAS_CORETYPE=SkylakeX`` (on a CPU with AVX-512:
``OPENBLAS_CORETYPE=SkylakeX python -m pytest tests/integration/test_v01_identity.py``), and to
1e-12 relative, with every discrete outcome exact, under any other kernel; a second test checks
that today's design on this CPU is v0.1's to rounding.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from baselines.reproduce import metrics_dict, run_reproduction
from swarm_env.physics.params import QuadParams
from swarm_env.physics.quadrotor import linear_model
from swarm_env.swarm import simulator
from swarm_env.swarm.lqri import LQRIConfig, LQRIGains, lqri_gains

DATA = Path(__file__).resolve().parents[1] / "data"
GOLDEN = json.loads((DATA / "v01_reproduce.json").read_text())["runs"]
V01_GAINS = json.loads((DATA / "v01_gains.json").read_text())
#: v0.1's OpenBLAS kernel: under it the replay is compared bit for bit
BIT_EXACT = os.environ.get("OPENBLAS_CORETYPE") == "SkylakeX"


def _close(ours: object, theirs: object) -> bool:
    """Equal, or (floats, nested in lists) within 1e-12 relative: a kernel's last-bit rounding."""
    if isinstance(theirs, float) and isinstance(ours, float):
        return ours == theirs or math.isclose(ours, theirs, rel_tol=1e-12, abs_tol=1e-15)
    if isinstance(theirs, list) and isinstance(ours, list):
        return len(ours) == len(theirs) and all(_close(a, b) for a, b in zip(ours, theirs, strict=True))
    return ours == theirs


def _v01_gains() -> LQRIGains:
    poles = np.array(V01_GAINS["poles_real"]) + 1j * np.array(V01_GAINS["poles_imag"])
    return LQRIGains(kp=np.array(V01_GAINS["kp"]), ki=np.array(V01_GAINS["ki"]), poles=poles, dt=0.01)


def _todays_gains() -> LQRIGains:
    a, b = linear_model(QuadParams())
    config = LQRIConfig()
    return lqri_gains(a, b, config.q, config.r, 0.01)


def test_todays_design_is_v01s_to_rounding() -> None:
    today, v01 = _todays_gains(), _v01_gains()
    assert np.allclose(today.kp, v01.kp, rtol=1e-9, atol=1e-9)
    assert np.allclose(today.ki, v01.ki, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("run", sorted(GOLDEN))
def test_v01_scenarios_replay_bit_for_bit(run: str, monkeypatch: pytest.MonkeyPatch) -> None:
    config = LQRIConfig()

    def v01_design(a, b, q, r, dt):  # the golden runs all use the appendix's design at 0.01 s
        assert np.array_equal(q, config.q) and np.array_equal(r, config.r) and dt == 0.01
        return _v01_gains()

    monkeypatch.setattr(simulator, "lqri_gains", v01_design)
    scenario, law = run.split("/")
    metrics = metrics_dict(run_reproduction(scenario, law, seed=0))
    assert metrics["duration_s"] == GOLDEN[run]["duration_s"]
    for ours, theirs in zip(metrics["drones"], GOLDEN[run]["drones"], strict=True):
        mine = {k: ours[k] for k in theirs}
        if BIT_EXACT:  # JSON floats round-trip exactly: == is bit equality here
            assert mine == theirs, ours["id"]
        else:
            assert all(_close(mine[k], theirs[k]) for k in theirs), (ours["id"], mine, theirs)
