"""The operating envelope of an airframe over a ship's deck: when a recovery may be attempted.

Ships set Ship Helicopter Operating Limits (SHOL): a chart of the relative wind's speed against
its azimuth, plus deck-motion limits, inside which a recovery may be attempted. The chart's
rejection criteria are **power and control margin in the local deck wind** (Hoencamp, White and
Perfect, the SHOL flight-test practice; Forrest, Owen, Padfield and Hodge, "Ship-Helicopter
Operating Limits Prediction Using Piloted Flight Simulation and Time-Accurate Airwakes",
J. Aircraft 49(4), 2012), and the deck-motion limits of STANAG 4154 (RMS roll 2.5 deg, RMS
pitch 1.5 deg, RMS heave velocity 1.0 m/s; as cited by Chen et al., J. Mar. Sci. Eng. 12(9):1591,
2024). For a multirotor, *control* is its tilt (the only way it makes a horizontal force) and
*power* its thrust. :class:`EnvelopeCriteria` states the criteria; :func:`compute_envelope` maps
them over relative wind speed x azimuth for an airframe; :func:`assess_wind` and
:func:`deck_within_limits` are the same criteria on measured inputs (the swarm layer's
:func:`swarm_env.swarm.envelope_check.classify_worlds` applies them to each episode).

Criteria (all at the **gust allowance** ``U_g = U + k sigma_u``, ``U`` the mean relative wind at
the hold height, ``sigma_u`` its along-wind gust standard deviation, ``k`` = ``gust_factor``):

* the trim tilt (:func:`swarm_env.physics.quadrotor.trim_in_wind`, the simulator's own
  equations with the airframe's drag) at ``U_g`` must stay within the attitude limit less a
  control margin along the final descent over every pad;
* the trim thrust at ``U_g`` must leave ``thrust_margin`` of the airframe's full thrust;
* the deck motion at the pads (RMS roll, pitch and heave velocity over the preceding window)
  within STANAG 4154's limits.

Verdicts: ``GO`` (0) every criterion holds: a recovery may be attempted. ``HOLD`` (1): the
airframe can hold station (tilt at ``U_g`` within the attitude limit itself, thrust within its
full thrust, at the hold point) but a landing criterion fails: hold, do not land. ``NO_FLY`` (2):
beyond the airframe: at ``U_g`` it cannot hold station at all.

Why these numbers (defaults of :class:`EnvelopeCriteria`):

* ``attitude_limit_deg = 35``: the tilt at which the 0.7-0.9 kg class flies its top speed, the
  level ``paper_quad``'s drag is identified at (:mod:`swarm_env.physics.airframe`; PX4's
  ``MPC_TILTMAX_AIR`` default is 45 deg). ``heavy_maritime`` is Froude-similar, same limit.
* ``control_margin_deg = 10``: SHOL trials reject a test point when less than about 10 % of a
  control's travel is left; a multirotor needs more, because its tilt is both its trim and its
  only lateral control: 10 deg is what the **peak** gust takes beyond the 2-sigma allowance at the
  GO boundary. At either airframe's GO limit (turbulence intensity 0.167) the mean + 3 sigma gust
  (about the largest of a 10-minute record: a Gaussian along-wind gust with the MIL integral
  time scale of about 4 s has some 150 independent samples in 10 min, ``sqrt(2 ln 150) = 3.2``)
  needs 30.5 deg, still within the 35 deg limit (a test measures it).
* ``gust_factor = 2``: the allowance is the along-wind speed exceeded 2.3 % of the time
  (Gaussian); transient gusts beyond it come out of the control margin above.
* ``turbulence_intensity = 0.167`` (for the chart only; an episode uses its own measured sigma):
  ``sigma_u / U`` of MIL-F-8785C's low-altitude model paired with its own wind (``sigma_w = 0.1
  W20``, the presets' ``turbulence="mean_wind"``) at 15 m above the sea, the hold height of the
  sea-state presets (10 m over a deck 5 m above the water), with ISO 19901-1's shear exponent
  0.11: ``0.1 / (0.177 + 0.000823 h_ft)^0.4 / (15 / 6.096)^0.11``.
* ``thrust_margin = 0.3``: at least 30 % of full thrust left above the trim, for the wave-off
  climb and the differential thrust that is a multirotor's torque. The trim thrust grows faster
  than ``m g / cos(tilt)``: the tilted rotor disc takes the relative wind through its body-z drag
  (``d_z = 0.55 N/(m/s)`` of induced-inflow damping and ``c_z = 2 c_x``, the airframes' data). So
  with thrust-to-weight 2.5 the thrust margin binds **first**, about 0.2 m/s (``paper_quad``) and
  0.3 m/s (``heavy_maritime``) of mean wind before the tilt criterion (a test measures it): paper
  quad GO to 12.05 m/s, tilt alone 12.23 m/s; heavy GO to 19.65 m/s, tilt alone 19.94 m/s.

Azimuth. A symmetric quad's trim hardly depends on where the wind comes from: its drag is the
same along its x and y axes and the quadratic term scales with the air speed's norm, so the trim
tilt and thrust are the same from every azimuth (to 1e-9 deg; the drone's yaw taken along the
deck's x axis, as on its slot). The
azimuth enters through the ship's **air wake** (:class:`~swarm_env.physics.wind.AirwakeConfig`,
when given): for relative winds that carry the hangar's wake over a pad (winds over the bow, the
hangar at the flight deck's forward edge), the air along the final descent over that pad has the
wake's deficit, downdraft and added turbulence, and the criteria hold at every point of the path.
With the parametric wake's defaults the shelter outweighs the added turbulence for the tilt
(deficit 0.8 U against ``k`` x 0.15 U of added gust), and the downdraft (0.15 U) costs thrust that
the 30 % margin still covers; so the envelopes of both airframes are the same at every azimuth
to the chart's resolution. A CFD or flight-test wake for a real ship would change that; the
envelope takes it through the same path.

Heights. ``U`` is the mean relative wind at the **hold height** (the windiest point of the
recovery: the profile only decreases below it); the descent's points use it too (conservative).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numba as nb
import numpy as np
from numpy.typing import ArrayLike

from swarm_env import validation as v
from swarm_env.errors import ConfigError
from swarm_env.physics.airframe import AirframeConfig
from swarm_env.physics.params import QuadParams
from swarm_env.physics.quadrotor import trim_in_wind
from swarm_env.physics.wind import AirwakeConfig, airwake_at

__all__ = [
    "GO",
    "HOLD",
    "NO_FLY",
    "VERDICT_LABELS",
    "Envelope",
    "EnvelopeCriteria",
    "EnvelopeVerdict",
    "FlightModel",
    "WindAssessment",
    "assess_wind",
    "compute_envelope",
    "deck_within_limits",
    "flight_model",
    "verdict_labels",
    "window_mean_square",
]

#: A recovery may be attempted.
GO = 0
#: The airframe can hold station but must not land.
HOLD = 1
#: Beyond the airframe: it cannot hold station.
NO_FLY = 2


class EnvelopeVerdict(enum.IntEnum):
    """An envelope cell's or an episode's verdict (module docstring)."""

    GO = GO
    HOLD = HOLD
    NO_FLY = NO_FLY

    @property
    def label(self) -> str:
        """The lower-case name: ``"go"``, ``"hold"``, ``"no_fly"``."""
        return self.name.lower()


#: The labels of the verdict codes, in code order.
VERDICT_LABELS = tuple(verdict.label for verdict in EnvelopeVerdict)

_SOURCES = (
    ("attitude_limit_deg", "the 0.7-0.9 kg class's tilt at its top speed (paper_quad's drag identification point)"),
    ("control_margin_deg", "SHOL control-margin rejection (Forrest et al., J. Aircraft 49(4) 2012; Hoencamp, White, "
     "Perfect); sized so the mean + 3 sigma peak gust stays within the attitude limit at the GO boundary"),
    ("gust_factor", "mean + 2 sigma: the along-wind speed exceeded 2.3 % of the time (Gaussian gusts)"),
    ("turbulence_intensity", "MIL-F-8785C low altitude, sigma_w = 0.1 W20 paired with its wind, at 15 m, alpha 0.11"),
    ("thrust_margin", "SHOL power-margin rejection; a multirotor's wave-off climb and differential-thrust torque"),
    ("roll_rms_limit_deg", "STANAG 4154 (as cited by Chen et al., J. Mar. Sci. Eng. 12(9):1591, 2024)"),
    ("pitch_rms_limit_deg", "STANAG 4154"),
    ("heave_velocity_rms_limit_mps", "STANAG 4154"),
)  # fmt: skip


@dataclass(frozen=True)
class EnvelopeCriteria:
    """The rejection criteria of the envelope (module docstring for each default's reason).

    Attributes:
        attitude_limit_deg: the largest tilt the airframe's attitude loop commands, deg, in (0, 80].
        control_margin_deg: tilt kept free of the trim for control, deg, in [0, attitude limit).
        gust_factor: k of the gust allowance ``U + k sigma_u``, in [0, 5].
        turbulence_intensity: ``sigma_u / U`` the chart assumes, in [0, 1] (an episode's own
            measured sigma replaces it in :func:`assess_wind`).
        thrust_margin: the fraction of full thrust that must be left above the trim thrust, in [0, 1).
        roll_rms_limit_deg: STANAG 4154 RMS roll, deg, > 0.
        pitch_rms_limit_deg: STANAG 4154 RMS pitch, deg, > 0.
        heave_velocity_rms_limit_mps: STANAG 4154 RMS heave velocity at the pad, m/s, > 0.
        descent_heights_m: heights above the deck at which the final descent over each pad is
            checked, m (each in (0, 100]).
        sources: ``(field, source)`` pairs.
    """

    attitude_limit_deg: float = 35.0
    control_margin_deg: float = 10.0
    gust_factor: float = 2.0
    turbulence_intensity: float = 0.167
    thrust_margin: float = 0.3
    roll_rms_limit_deg: float = 2.5
    pitch_rms_limit_deg: float = 1.5
    heave_velocity_rms_limit_mps: float = 1.0
    descent_heights_m: tuple[float, ...] = (0.5, 2.0, 4.0, 6.0, 7.5, 9.0)
    sources: tuple[tuple[str, str], ...] = field(default=_SOURCES, compare=False)

    def __post_init__(self) -> None:
        limit = v.finite("attitude_limit_deg", self.attitude_limit_deg)
        if not 0.0 < limit <= 80.0:
            raise ConfigError(f"attitude_limit_deg: expected a value in (0, 80] deg, got {self.attitude_limit_deg!r}")
        margin = v.finite("control_margin_deg", self.control_margin_deg)
        if not 0.0 <= margin < limit:
            raise ConfigError(
                f"control_margin_deg: expected a value in [0, attitude_limit_deg = {limit:g}) deg, "
                f"got {self.control_margin_deg!r}"
            )
        v.in_range("gust_factor", self.gust_factor, 0.0, 5.0)
        v.in_range("turbulence_intensity", self.turbulence_intensity, 0.0, 1.0)
        thrust = v.finite("thrust_margin", self.thrust_margin)
        if not 0.0 <= thrust < 1.0:
            raise ConfigError(f"thrust_margin: expected a fraction in [0, 1), got {self.thrust_margin!r}")
        for name in ("roll_rms_limit_deg", "pitch_rms_limit_deg", "heave_velocity_rms_limit_mps"):
            v.positive(name, getattr(self, name))
        heights = v.float_array("descent_heights_m", self.descent_heights_m, (len(tuple(self.descent_heights_m)),))
        if heights.size == 0 or np.any(heights <= 0.0) or np.any(heights > 100.0):
            raise ConfigError(
                f"descent_heights_m: expected one or more heights in (0, 100] m, got {tuple(self.descent_heights_m)!r}"
            )
        object.__setattr__(self, "descent_heights_m", tuple(float(h) for h in heights))

    @property
    def landing_tilt_limit_deg(self) -> float:
        """The attitude limit less the control margin, deg: the largest trim tilt a landing may need."""
        return self.attitude_limit_deg - self.control_margin_deg

    def to_json(self) -> dict[str, Any]:
        """The criteria and their sources, JSON-ready."""
        out: dict[str, Any] = {
            name: getattr(self, name)
            for name in (
                "attitude_limit_deg", "control_margin_deg", "gust_factor", "turbulence_intensity", "thrust_margin",
                "roll_rms_limit_deg", "pitch_rms_limit_deg", "heave_velocity_rms_limit_mps",
            )
        }  # fmt: skip
        out["descent_heights_m"] = list(self.descent_heights_m)
        out["landing_tilt_limit_deg"] = self.landing_tilt_limit_deg
        out["sources"] = dict(self.sources)
        return out


class FlightModel(NamedTuple):
    """What the wind criteria need of an airframe: its rigid body, drag and full thrust.

    Attributes:
        quad: the rigid body of eqs. (1)-(4).
        drag: ``(d_x, d_y, d_z, c_x, c_y, c_z)`` (:func:`swarm_env.physics.wind.drag_force`).
        thrust_max_n: four rotors' full thrust, N.
    """

    quad: QuadParams
    drag: tuple[float, float, float, float, float, float]
    thrust_max_n: float


def flight_model(airframe: AirframeConfig) -> FlightModel:
    """The :class:`FlightModel` of an airframe."""
    if not isinstance(airframe, AirframeConfig):
        raise ConfigError(f"airframe: expected an AirframeConfig, got {type(airframe).__name__}")
    return FlightModel(airframe.quad, airframe.drag_coefficients, airframe.thrust_max_n)


class WindAssessment(NamedTuple):
    """The wind criteria at given relative winds (:func:`assess_wind`), each of the inputs' shape.

    Attributes:
        tilt_deg: the largest trim tilt along the final descent over the pads at the gust allowance, deg.
        thrust_ratio: the largest trim thrust there over full thrust.
        hold_tilt_deg: the trim tilt at the hold point (free stream) at the gust allowance, deg.
        hold_thrust_ratio: the trim thrust there over full thrust.
        verdict: int8 GO / HOLD / NO_FLY from the wind alone.
    """

    tilt_deg: np.ndarray
    thrust_ratio: np.ndarray
    hold_tilt_deg: np.ndarray
    hold_thrust_ratio: np.ndarray
    verdict: np.ndarray


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _wake_rows(
    aw: np.ndarray, wod: np.ndarray, points: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """:func:`airwake_at` for every wind ``wod[r]`` (e_x, e_y, U) at every point ``points[p]`` (dx, dy, zeta),
    in deck axes (heading 0): ``out[r, p] = (dw_x, dw_y, dw_z, sigma_add)``."""
    for r in range(wod.shape[0]):
        for p in range(points.shape[0]):
            res = airwake_at(aw, wod[r, 0], wod[r, 1], wod[r, 2], 1.0, 0.0, points[p, 0], points[p, 1], points[p, 2])
            for k in range(4):
                out[r, p, k] = res[k]


def _trim(model: FlightModel, air: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trim tilt (deg) and thrust ratio for air velocities (..., 3) in deck axes, the drone's yaw along deck x."""
    trim = trim_in_wind(air, np.zeros(air.shape[:-1]), params=model.quad, drag=model.drag)
    return trim.tilt_deg, trim.thrust / model.thrust_max_n


def assess_wind(
    model: FlightModel | AirframeConfig,
    speed_mps: ArrayLike,
    azimuth_deg: ArrayLike,
    gust_sigma_mps: ArrayLike,
    *,
    criteria: EnvelopeCriteria | None = None,
    airwake: AirwakeConfig | None = None,
    pads_deck_xy: ArrayLike | None = None,
) -> WindAssessment:
    """The wind criteria (module docstring) at mean relative winds of given speed, azimuth and gust sigma.

    Args:
        model: the airframe, or its :class:`FlightModel`.
        speed_mps: mean relative wind speed at the hold height, m/s, >= 0 (any shape).
        azimuth_deg: where the relative wind comes **from**, deg clockwise from the bow (0: over the
            bow, a headwind; 90: from starboard; 180: from astern), broadcast against ``speed_mps``.
        gust_sigma_mps: the along-wind gust standard deviation, m/s, >= 0, broadcast likewise.
        criteria: default :class:`EnvelopeCriteria`.
        airwake: the ship's air wake (``None`` or disabled: none); needs ``pads_deck_xy``.
        pads_deck_xy: (P, 2) the landing pads in deck coordinates, m: the descent is checked over each.

    Returns:
        The per-wind figures and wind-only verdicts, of the broadcast shape.

    Raises:
        ConfigError: for negative or non-finite speeds or sigmas, non-finite azimuths, or an air
            wake without pads.
    """
    crit = EnvelopeCriteria() if criteria is None else criteria
    fm = flight_model(model) if isinstance(model, AirframeConfig) else model
    u, chi, sigma = np.broadcast_arrays(
        np.asarray(speed_mps, dtype=np.float64), np.asarray(azimuth_deg, dtype=np.float64),
        np.asarray(gust_sigma_mps, dtype=np.float64),
    )  # fmt: skip
    for name, a in (("speed_mps", u), ("gust_sigma_mps", sigma)):
        if not np.all(np.isfinite(a)) or np.any(a < 0.0):
            bad = a[~(np.isfinite(a) & (a >= 0.0))].flat[0]
            raise ConfigError(f"{name}: expected finite values >= 0 m/s, got {float(bad)!r}")
    if not np.all(np.isfinite(chi)):
        raise ConfigError(f"azimuth_deg: expected finite values, got {float(chi[~np.isfinite(chi)].flat[0])!r}")
    shape = u.shape
    u, chi, sigma = u.reshape(-1), np.radians(chi.reshape(-1)), sigma.reshape(-1)
    # the direction the air moves towards in deck axes (x bow, y port): from the bow it moves aft
    e = np.column_stack([-np.cos(chi), np.sin(chi)])
    k = crit.gust_factor
    gust = u + k * sigma
    free = np.column_stack([gust[:, None] * e, np.zeros(u.size)])
    hold_tilt, hold_thrust = _trim(fm, free)
    tilt, thrust = hold_tilt.copy(), hold_thrust.copy()
    if airwake is not None and airwake.enabled:
        if pads_deck_xy is None:
            raise ConfigError("pads_deck_xy: expected (P, 2) pad positions with an air wake, got None")
        pads = np.asarray(pads_deck_xy, dtype=np.float64)
        if pads.ndim != 2 or pads.shape[1] != 2 or pads.shape[0] == 0 or not np.all(np.isfinite(pads)):
            raise ConfigError(f"pads_deck_xy: expected finite (P, 2) deck coordinates, P >= 1, got shape {pads.shape}")
        heights = np.asarray(crit.descent_heights_m)
        points = np.column_stack([np.repeat(pads, heights.size, axis=0), np.tile(heights, pads.shape[0])])
        wod = np.ascontiguousarray(np.column_stack([e, u]))
        wake = np.empty((u.size, points.shape[0], 4))
        _wake_rows(airwake.params, wod, np.ascontiguousarray(points), wake)
        inside = np.any(wake != 0.0, axis=2)
        if np.any(inside):
            r, p = np.nonzero(inside)
            mean = u[r, None] * e[r] + wake[r, p, :2]
            speed = np.hypot(mean[:, 0], mean[:, 1])
            direction = np.where(speed[:, None] > 0, mean / np.maximum(speed, 1e-12)[:, None], e[r])
            # the added wake turbulence adds to the free stream's in quadrature (its own definition)
            local = speed + k * np.hypot(sigma[r], wake[r, p, 3])
            air = np.column_stack([local[:, None] * direction, wake[r, p, 2]])
            t_in, f_in = _trim(fm, air)
            np.maximum.at(tilt, r, t_in)
            np.maximum.at(thrust, r, f_in)
    holds = (hold_tilt <= crit.attitude_limit_deg) & (hold_thrust <= 1.0)
    lands = (tilt <= crit.landing_tilt_limit_deg) & (thrust <= 1.0 - crit.thrust_margin)
    verdict = np.where(~holds, NO_FLY, np.where(lands, GO, HOLD)).astype(np.int8)
    return WindAssessment(
        tilt.reshape(shape), thrust.reshape(shape), hold_tilt.reshape(shape), hold_thrust.reshape(shape),
        verdict.reshape(shape),
    )  # fmt: skip


def deck_within_limits(
    roll_rms_deg: ArrayLike, pitch_rms_deg: ArrayLike, heave_velocity_rms_mps: ArrayLike,
    criteria: EnvelopeCriteria | None = None,
) -> np.ndarray:  # fmt: skip
    """Whether deck motion statistics are within STANAG 4154's limits (each limit inclusive); broadcast shape."""
    crit = EnvelopeCriteria() if criteria is None else criteria
    return (
        (np.asarray(roll_rms_deg) <= crit.roll_rms_limit_deg)
        & (np.asarray(pitch_rms_deg) <= crit.pitch_rms_limit_deg)
        & (np.asarray(heave_velocity_rms_mps) <= crit.heave_velocity_rms_limit_mps)
    )


def verdict_labels(verdict: np.ndarray) -> np.ndarray:
    """``"go"`` / ``"hold"`` / ``"no_fly"`` for each code of ``verdict`` (same shape)."""
    return np.asarray(VERDICT_LABELS, dtype=object)[np.asarray(verdict, dtype=np.int64)]


def _limit(speeds: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Per column of ``ok`` (S, A): the largest speed up to which every speed is ok (NaN if the first is not)."""
    run = np.cumprod(ok, axis=0).astype(bool)
    count = run.sum(axis=0)
    out = np.full(ok.shape[1], np.nan)
    out[count > 0] = speeds[count[count > 0] - 1]
    return out


@dataclass(frozen=True, eq=False)
class Envelope:
    """An airframe's operating envelope over relative wind speed x azimuth (:func:`compute_envelope`).

    The deck-motion limits are not a function of the wind: every cell assumes a deck within them
    (an episode outside them is HOLD whatever its wind, :func:`deck_within_limits`).

    Attributes:
        airframe: the airframe's name.
        speeds_mps: (S,) mean relative wind speeds at the hold height, m/s.
        azimuths_deg: (A,) where the relative wind comes from, deg clockwise from the bow.
        verdict: (S, A) int8 GO / HOLD / NO_FLY.
        tilt_deg: (S, A) the largest trim tilt of the final descent at the gust allowance, deg.
        thrust_ratio: (S, A) the largest trim thrust there over full thrust.
        hold_tilt_deg: (S, A) the trim tilt at the hold point at the gust allowance, deg.
        criteria: the criteria.
        airwake: the air wake the descent was checked in (``None``: none).
        pads_deck_xy: (P, 2) the pads the descent was checked over, m (empty without a wake).
    """

    airframe: str
    speeds_mps: np.ndarray
    azimuths_deg: np.ndarray
    verdict: np.ndarray
    tilt_deg: np.ndarray
    thrust_ratio: np.ndarray
    hold_tilt_deg: np.ndarray
    criteria: EnvelopeCriteria
    airwake: AirwakeConfig | None = None
    pads_deck_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def __post_init__(self) -> None:
        for name in ("speeds_mps", "azimuths_deg", "verdict", "tilt_deg", "thrust_ratio", "hold_tilt_deg",
                     "pads_deck_xy"):  # fmt: skip
            getattr(self, name).setflags(write=False)

    @property
    def go_limit_mps(self) -> np.ndarray:
        """(A,) per azimuth the largest speed up to which every cell is GO, m/s (NaN: not even the first)."""
        return _limit(self.speeds_mps, self.verdict == GO)

    @property
    def fly_limit_mps(self) -> np.ndarray:
        """(A,) per azimuth the largest speed up to which no cell is NO_FLY, m/s."""
        return _limit(self.speeds_mps, self.verdict != NO_FLY)

    def to_json(self) -> dict[str, Any]:
        """The envelope as JSON-ready data: axes, verdict codes and labels, per-cell figures, limits, criteria."""

        def grid(a: np.ndarray, digits: int) -> list[list[float]]:
            return np.round(a.astype(np.float64), digits).tolist()

        def limits(a: np.ndarray) -> list[float | None]:
            return [None if math.isnan(x) else float(x) for x in a]

        return {
            "airframe": self.airframe,
            "speeds_mps": self.speeds_mps.tolist(),
            "azimuths_deg": self.azimuths_deg.tolist(),
            "azimuth_convention": "where the relative wind comes from, deg clockwise from the bow (0 headwind, "
            "90 from starboard, 180 from astern)",
            "speed_convention": "mean relative wind at the hold height, m/s; the gust allowance is mean + "
            f"{self.criteria.gust_factor:g} sigma with sigma = {self.criteria.turbulence_intensity:g} x mean",
            "verdict_codes": {label: code for code, label in enumerate(VERDICT_LABELS)},
            "verdict": self.verdict.astype(int).tolist(),
            "tilt_deg": grid(self.tilt_deg, 3),
            "hold_tilt_deg": grid(self.hold_tilt_deg, 3),
            "thrust_ratio": grid(self.thrust_ratio, 4),
            "go_limit_mps": limits(self.go_limit_mps),
            "fly_limit_mps": limits(self.fly_limit_mps),
            "criteria": self.criteria.to_json(),
            "airwake": None if self.airwake is None else {
                f: getattr(self.airwake, f) for f in self.airwake.__dataclass_fields__
            },
            "pads_deck_xy": self.pads_deck_xy.tolist(),
        }  # fmt: skip


def compute_envelope(
    airframe: AirframeConfig,
    *,
    speeds_mps: ArrayLike | None = None,
    azimuths_deg: ArrayLike | None = None,
    criteria: EnvelopeCriteria | None = None,
    airwake: AirwakeConfig | None = None,
    pads_deck_xy: ArrayLike | None = None,
) -> Envelope:
    """The airframe's GO / HOLD / NO_FLY envelope over relative wind speed x azimuth (module docstring).

    Each cell's gust sigma is ``criteria.turbulence_intensity`` times its speed.

    Args:
        airframe: the airframe.
        speeds_mps: (S,) mean relative wind speeds, m/s, >= 0 (default 0 to 35 by 0.5).
        azimuths_deg: (A,) azimuths the wind comes from, deg (default 0 to 355 by 5).
        criteria: default :class:`EnvelopeCriteria`.
        airwake: the ship's air wake to check the descent in (default none).
        pads_deck_xy: (P, 2) pads in deck coordinates, m (needed with an air wake).

    Raises:
        ConfigError: for an airframe that is not an :class:`AirframeConfig`, negative or
            non-finite speeds, non-finite azimuths, empty axes, or an air wake without pads.
    """
    fm = flight_model(airframe)
    crit = EnvelopeCriteria() if criteria is None else criteria
    if not isinstance(crit, EnvelopeCriteria):
        raise ConfigError(f"criteria: expected an EnvelopeCriteria, got {type(crit).__name__}")
    s = np.arange(0.0, 35.0 + 1e-9, 0.5) if speeds_mps is None else np.asarray(speeds_mps, dtype=np.float64).ravel()
    a = np.arange(0.0, 360.0, 5.0) if azimuths_deg is None else np.asarray(azimuths_deg, dtype=np.float64).ravel()
    for name, axis, low in (("speeds_mps", s, 0.0), ("azimuths_deg", a, -np.inf)):
        if axis.size == 0:
            raise ConfigError(f"{name}: expected one or more values, got none")
        bad = ~np.isfinite(axis) | (axis < low)
        if np.any(bad):
            what = "finite speeds >= 0 m/s" if low == 0.0 else "finite azimuths, deg"
            raise ConfigError(f"{name}: expected {what}, got {float(axis[bad][0])!r}")
    speed, azimuth = np.meshgrid(s, a, indexing="ij")
    res = assess_wind(
        fm, speed, azimuth, crit.turbulence_intensity * speed, criteria=crit, airwake=airwake, pads_deck_xy=pads_deck_xy
    )
    wake = airwake if airwake is not None and airwake.enabled else None
    pads = np.zeros((0, 2)) if wake is None or pads_deck_xy is None else np.array(pads_deck_xy, dtype=np.float64)
    return Envelope(
        airframe=airframe.name, speeds_mps=s.copy(), azimuths_deg=a.copy(), verdict=res.verdict,
        tilt_deg=res.tilt_deg, thrust_ratio=res.thrust_ratio, hold_tilt_deg=res.hold_tilt_deg, criteria=crit,
        airwake=wake, pads_deck_xy=pads,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------------
# Deck-motion statistics over a window


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _window_mean(cx: float, sx: float, x: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """``(1 - e^{-ix}) / (ix)``, the window mean of ``e^{i W tau}`` (``x = W T``), from ``cos x`` and ``sin x``."""
    if abs(x) < 1e-4:  # the series, where the quotients lose digits
        return 1.0 - x * x / 6.0, -0.5 * x + x * x * x / 24.0
    return sx / x, (cx - 1.0) / x


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _window_rows(
    re: np.ndarray, im: np.ndarray, omega: np.ndarray, window: float, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``re``, ``im``: (W, K, S) amplitudes; ``out``: (W, S) mean squares (see :func:`window_mean_square`)."""
    n_worlds, n, n_signals = re.shape
    c = np.empty(n)
    s = np.empty(n)
    acc = np.zeros(n_signals)
    for w in range(n_worlds):
        for j in range(n):
            # cos and sin of (w_j +- w_k) T from the components' own: no trigonometry per pair
            c[j] = math.cos(omega[w, j] * window)
            s[j] = math.sin(omega[w, j] * window)
        acc[:] = 0.0
        for j in range(n):
            for k in range(j, n):
                sr, si = _window_mean(c[j] * c[k] - s[j] * s[k], s[j] * c[k] + c[j] * s[k],
                                      (omega[w, j] + omega[w, k]) * window)  # fmt: skip
                dr, di = _window_mean(c[j] * c[k] + s[j] * s[k], s[j] * c[k] - c[j] * s[k],
                                      (omega[w, j] - omega[w, k]) * window)  # fmt: skip
                weight = 1.0 if j == k else 2.0  # the (k, j) term equals the (j, k) term
                for q in range(n_signals):
                    ar, ai, br, bi = re[w, j, q], im[w, j, q], re[w, k, q], im[w, k, q]
                    pr, pi = ar * br - ai * bi, ar * bi + ai * br  # b_j b_k
                    qr, qi = ar * br + ai * bi, ai * br - ar * bi  # b_j conj(b_k)
                    acc[q] += weight * ((pr * sr - pi * si) + (qr * dr - qi * di))
        for q in range(n_signals):
            out[w, q] = 0.5 * acc[q]


def window_mean_square(amplitudes: np.ndarray, omega: np.ndarray, window_s: float) -> np.ndarray:
    """The exact mean square over the last ``window_s`` seconds of sums of sinusoids.

    Signal ``s`` of world ``w`` is ``y(t + tau) = Re(sum_k b[w, s, k] exp(i omega[w, k] tau))``,
    ``t`` now; its mean square over ``tau`` in ``[-T, 0]`` is, in closed form,
    ``1/2 Re sum_jk [b_j b_k M(w_j + w_k) + b_j conj(b_k) M(w_j - w_k)]`` with
    ``M(W) = (1 - exp(-i W T)) / (i W T)`` (the window mean of ``exp(i W tau)``): ``K^2 / 2`` terms
    per world, no sampling.

    Args:
        amplitudes: (W, S, K) complex amplitudes at the current time.
        omega: (W, K) frequencies, rad/s (any sign).
        window_s: T, s, > 0.

    Returns:
        (W, S) mean squares, in the signals' units squared.
    """
    b = np.asarray(amplitudes, dtype=np.complex128)
    w = np.ascontiguousarray(omega, dtype=np.float64)
    if b.ndim != 3 or w.shape != (b.shape[0], b.shape[2]):
        raise ValueError(f"amplitudes (W, S, K) and omega (W, K): got shapes {b.shape} and {w.shape}")
    out = np.empty(b.shape[:2])
    t = np.swapaxes(b, 1, 2)  # (W, K, S): the signals of a component side by side
    _window_rows(np.ascontiguousarray(t.real), np.ascontiguousarray(t.imag), w, v.positive("window_s", window_s), out)
    return out
