"""The names and defaults the command line shows, importable without the simulator.

``swarm-land --help``, each sub-command's ``--help`` and usage errors answer without importing
numba, scipy or the simulator (which cost about 1.5 s and 170 MB at start-up): the parsers take
the names from here. Each is the simulator's own, copied; ``tests/integration/test_input_holes.py``
checks that they agree.
"""

from __future__ import annotations

__all__ = ["ENVELOPE_VERDICTS", "LAWS", "ON_SLOT_ERROR_M", "SAFE_NORMAL_SPEED_MPS", "SAFE_TILT_DEG", "SCENARIO_PRESETS"]

#: :data:`swarm_env.swarm.lqri.LAWS`.
LAWS = ("paper", "tracking")
#: :func:`swarm_env.swarm.scenario.scenario_names`.
SCENARIO_PRESETS = ("paper", "rough_sea", "sea_state_4", "sea_state_6")
#: The defaults of :class:`swarm_env.swarm.outcomes.SafetyThresholds`: m/s, deg, m.
SAFE_NORMAL_SPEED_MPS = 1.0
SAFE_TILT_DEG = 20.0
ON_SLOT_ERROR_M = 1.0
#: :data:`swarm_env.physics.envelope.VERDICT_LABELS` (``swarm-land envelope``).
ENVELOPE_VERDICTS = ("go", "hold", "no_fly")
