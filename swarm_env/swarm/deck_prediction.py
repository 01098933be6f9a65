"""Deck-motion prediction: heave, heave rate, roll and pitch at deck points over the next seconds.

Two predictors answer the same question — "what will the deck do at these points in ``h`` seconds?"
— from different information, which each states in its ``information`` attribute:

- :class:`HistoryPredictor` (``"deck history"``): from the **sensed** deck pose only (what the
  drones receive, :attr:`SwarmSimulator.measured_deck <swarm_env.swarm.simulator.SwarmSimulator>`;
  the truth when deck sensing is off), fitted online.
- :class:`OraclePredictor` (``"oracle"``): the true future of the episode's sea realisation (a sum
  of components, or the deck's sinusoids), an upper bound for what prediction can buy.

Method of the history predictor
-------------------------------
One autoregressive model per world and per channel of the sensed deck pose — the deck origin's
height, roll, pitch, vertical velocity, roll rate and pitch rate (the six moving degrees of freedom
a ship's deck broadcast carries; surge, sway and yaw are the ship's steady course) —

    x[n] = a_1 x[n-1] + ... + a_p x[n-p] + c,

on samples ``sample_period_s`` apart (0.5 s: a ship's motion has its energy below ~1.5 rad/s in
encounter frequency, so 2 Hz samples it without aliasing), fitted by exponentially weighted least
squares (recursive least squares with a forgetting factor ``λ = exp(-Ts/memory_s)``: the normal
equations are updated with each new sample, and solved every ``refit_period_s``), forecast by
iterating the model (the multi-step gains, rows of the companion matrix's powers, are computed at each
refit so a forecast is one dot product per horizon). The point values follow from the rigid deck:
``z = z_O - sin(pitch) dx + cos(pitch) sin(roll) dy`` and its time derivative.
This is the time-series approach of Yumori (1981, "Real time prediction of ship response to ocean
waves using time series analysis", OCEANS 81, IEEE) and of the AR predictors reviewed by Fusco and
Ringwood (2010, "A study of the prediction requirements in real-time control of wave energy
converters", IEEE Trans. Sustainable Energy 3(1)) — an AR model identified on-line from the motion
record is what a ship-motion predictor needs when no wave measurement is available; the Kalman
formulation of Triantafyllou, Bodson and Athans (1983, "Real time estimation of ship motions using
Kalman filtering techniques", IEEE J. Oceanic Eng. OE-8(1), 9-20) is its state-space equivalent
with a fixed model. A sampled sinusoid is an exact AR(2) (``x[n] = 2 cos(ωTs) x[n-1] - x[n-2]``),
so a deck of sinusoids is predicted exactly after warm-up; an irregular sea's error grows with
horizon (measured in ``docs/models.md``, "Deck-motion prediction").

Each forecast starts from the latest sample: for a horizon of ``k`` decision periods the model is
iterated ``m = ceil(k/L)`` samples from the anchor ``m L - k`` decision periods back (``L`` decision
periods per sample), so every horizon on the decision grid is forecast without interpolation. The
sensed pose is ``age`` old (one control step, the sensing model's delay): horizons are counted from
the simulator's time, so the age is added, and between decision-grid points the two forecasts are
blended linearly.
The forecast, the multi-step gains, the update of the normal equations and the values at the points
are compiled loops (numba), over worlds, channels and horizons.

*Warm-up.* A ship logs its motion before the recovery starts; at :meth:`~HistoryPredictor.reset` the
predictor is fitted on the preceding ``warmup_s`` (300 s) of the world's deck motion, read from the
episode's sea realisation (the truth, without the deck sensing's noise: the ship's own motion log),
so the model is usable at t = 0. With ``warmup_s = 0`` it starts empty and needs about
``memory_s`` (120 s) of observations before its forecasts are worth using.

Quiescence index
----------------
:meth:`DeckPredictor.quiescence` is the Landing Period Designator's idea (Ferrier, Manganelli et al.,
the LPD's "Energy Index", which "identifies quiescent periods to initiate aircraft descent"): the
predicted deck motion over the next ``window_s`` against the deck limits. Here, per point,

    Q = max( rms(roll)/roll_limit, rms(pitch)/pitch_limit, rms(heave rate)/heave_rate_limit ),

the RMS taken over the forecast at ``step_s`` spacing (1 s) over ``(0, window_s]``, with the STANAG 4154
limits (RMS roll 2.5 deg, RMS pitch 1.5 deg, RMS heave velocity 1.0 m/s; :class:`DeckMotionLimits`).
``Q <= 1``: the deck is predicted to stay within every limit over the window (quiet); the square of
each ratio is the motion's energy over the window normalised by the limit's.

Cost (``benchmarks/deck_prediction.py``; figures in ``docs/models.md``): ``observe`` writes a sample
each decision period, updates the normal equations every ``L``-th and solves them every
``refit_period_s``; ``forecast`` is a gather and a dot product per horizon, vectorised over worlds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from swarm_env import validation as v
from swarm_env.errors import ConfigError
from swarm_env.physics.deck import sinusoid_motion
from swarm_env.physics.sea import sea_motion_at

#: A :class:`~swarm_env.swarm.simulator.SwarmSimulator` (not imported, even for type checking: the
#: simulator's recovery manager imports this module).
SwarmSimulator = Any

__all__ = [
    "CHANNELS",
    "FORECAST_NAMES",
    "INFORMATION",
    "PREDICTOR_KINDS",
    "DeckMotionLimits",
    "DeckPredictor",
    "HistoryPredictor",
    "OraclePredictor",
    "deck_motion_at",
    "make_predictor",
    "point_motion",
]

#: The last axis of :meth:`DeckPredictor.forecast`: heave about the mean deck height (m), heave rate
#: (m/s), roll and pitch (rad), at each point.
FORECAST_NAMES = ("heave", "heave_rate", "roll", "pitch")

#: The channels of the deck pose the history predictor models (deck origin height and vertical
#: velocity, roll, pitch and their rates), and their columns in a deck pose (``DECK_POSE_NAMES``).
CHANNELS = ("height", "roll", "pitch", "heave_rate", "roll_rate", "pitch_rate")
_POSE_COLUMNS = np.array([2, 6, 7, 5, 8, 9])

#: The history predictor's default regularisation on the true deck and on a sensed one.
RIDGE_EXACT, RIDGE_SENSED = 1e-6, 1e-3

#: The kinds :func:`make_predictor` builds and the information class each uses.
INFORMATION = {"history": "deck history", "oracle": "oracle"}
PREDICTOR_KINDS = tuple(INFORMATION)


@dataclass(frozen=True)
class DeckMotionLimits:
    """The deck motion limits the quiescence index is normalised by (STANAG 4154, RMS values).

    Attributes:
        roll_deg: RMS roll, deg, > 0 (2.5).
        pitch_deg: RMS pitch, deg, > 0 (1.5).
        heave_rate_mps: RMS heave velocity, m/s, > 0 (1.0).
    """

    roll_deg: float = 2.5
    pitch_deg: float = 1.5
    heave_rate_mps: float = 1.0

    def __post_init__(self) -> None:
        for name in ("roll_deg", "pitch_deg", "heave_rate_mps"):
            v.positive(name, getattr(self, name))

    def as_array(self) -> np.ndarray:
        """(4,) limits in :data:`FORECAST_NAMES` order, SI units (no limit on heave: ``inf``)."""
        return np.array([np.inf, self.heave_rate_mps, math.radians(self.roll_deg), math.radians(self.pitch_deg)])


# --------------------------------------------------------------------------------------------------
# The rigid deck: channels at a reference point -> values at deck points


def point_motion(channels: np.ndarray, mean: np.ndarray, points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Heave, heave rate, roll and pitch at deck points from the motion of a reference point.

    Args:
        channels: (W, H, 6) :data:`CHANNELS` at the reference point (its height in m, about any
            level), at H times.
        mean: (W, 3) the mean height (same level), roll and pitch (rad): the deck at rest.
        points: (N, 2) deck coordinates of the points, m.
        centre: (3,) the reference point in deck coordinates, m (the deck origin: zeros).

    Returns:
        (W, N, H, 4): :data:`FORECAST_NAMES` (heave about the resting deck's height at the point).
    """
    out = np.empty((channels.shape[0], points.shape[0], channels.shape[1], 4))
    _point_motion(
        np.ascontiguousarray(channels, dtype=np.float64),
        np.ascontiguousarray(mean, dtype=np.float64),
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(centre, dtype=np.float64),
        out,
    )
    return out


@nb.njit(cache=True, nogil=True)
def _point_motion(
    channels: np.ndarray, mean: np.ndarray, points: np.ndarray, centre: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    z = -centre[2]
    for w in range(channels.shape[0]):
        mr, mp = mean[w, 1], mean[w, 2]
        smp, cmp_, smr, cmr = math.sin(mp), math.cos(mp), math.sin(mr), math.cos(mr)
        for h in range(channels.shape[1]):
            r, p = channels[w, h, 1], channels[w, h, 2]
            rr, q = channels[w, h, 4], channels[w, h, 5]
            cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
            for n in range(points.shape[0]):
                x = points[n, 0] - centre[0]
                y = points[n, 1] - centre[1]
                rest = mean[w, 0] - smp * x + cmp_ * smr * y + cmp_ * cmr * z
                out[w, n, h, 0] = channels[w, h, 0] - sp * x + cp * sr * y + cp * cr * z - rest
                out[w, n, h, 1] = (
                    channels[w, h, 3] - cp * q * x + (cp * cr * rr - sp * sr * q) * y - (sp * cr * q + cp * sr * rr) * z
                )
                out[w, n, h, 2] = r
                out[w, n, h, 3] = p


def deck_motion_at(sim: SwarmSimulator, offsets_s: np.ndarray, worlds: np.ndarray | None = None) -> np.ndarray:
    """The true deck origin's :data:`CHANNELS` at times offset from each world's current time.

    Read from the episode's realisation (the sea's components, or the deck's sinusoids), past or
    future, without stepping the simulator. The height is about the deck origin's resting height
    (its initial height plus the deck's vertical translation).

    Args:
        sim: the simulator.
        offsets_s: (T,) times relative to each world's time, s.
        worlds: indices of the worlds (default all).

    Returns:
        (W', T, 6) :data:`CHANNELS` (m, rad, m/s, rad/s).
    """
    wa, sc = sim.world, sim.scenario
    idx = np.arange(sim.n_worlds) if worlds is None else np.asarray(worlds)
    tau = np.asarray(offsets_s, dtype=np.float64).reshape(-1)
    if sc.sea.enabled:
        motion = sea_motion_at(wa.sea_phasor[idx], wa.sea_coef[idx], tau)
        centre = np.asarray(sc.ship.centre_of_rotation, dtype=np.float64)
    else:
        t = sim.time[idx, None] + tau[None, :]
        motion = sinusoid_motion(wa.waves[idx], t)
        centre = np.zeros(3)
    # the origin's motion from the centre of rotation's: the lever arm of roll and pitch (deck.py's
    # ship_deck_pose_into, vertical rows); the deck of sinusoids turns about its origin (centre 0)
    # (the sea's and the sinusoids' motion are in CHANNELS order already, at the centre)
    origin = point_motion(motion, np.zeros((len(idx), 3)), np.zeros((1, 2)), centre)[:, 0]  # (W', T, 4)
    motion[..., 0] = origin[..., 0]
    motion[..., 3] = origin[..., 1]
    return motion


# --------------------------------------------------------------------------------------------------
# Input checks


def _points(points_deck_xy: Any) -> np.ndarray:
    p = np.asarray(points_deck_xy, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points_deck_xy: expected shape (N, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points_deck_xy: expected finite deck coordinates, got a NaN or inf")
    return p


def _horizons(horizons_s: Any, longest: float) -> np.ndarray:
    h = np.asarray(horizons_s, dtype=np.float64).reshape(-1)
    if h.size == 0 or not np.all(np.isfinite(h)) or np.any(h <= 0) or np.any(h > longest):
        raise ConfigError(f"horizons_s: expected horizons in (0, {longest:g}] s, got {np.round(h, 6).tolist()}")
    return h


# --------------------------------------------------------------------------------------------------
# Predictors


class DeckPredictor:
    """What the predictors share: the forecast at points and the quiescence index.

    Attributes:
        information: the information class of the predictor (``"deck history"`` or ``"oracle"``).
        n_worlds: W.
        decision_period_s: the time between :meth:`observe` calls, s.
        max_horizon_s: the longest horizon :meth:`forecast` takes, s.
    """

    information: str = ""
    max_horizon_s: float = 12.0

    def __init__(self, n_worlds: int, decision_period_s: float) -> None:
        self.n_worlds = v.positive_int("n_worlds", n_worlds)
        self.decision_period_s = v.positive("decision_period_s", decision_period_s)

    def reset(self, sim: SwarmSimulator, worlds: np.ndarray | None = None) -> None:
        """Start over for the worlds ``sim`` has just reset (indices or a mask; default all)."""
        raise NotImplementedError

    def observe(self, sim: SwarmSimulator) -> None:
        """Take in the deck as it is now; called once per decision period, after the step."""
        raise NotImplementedError

    def _channels(self, horizons: np.ndarray) -> np.ndarray:
        """(W, H, 6) :data:`CHANNELS` of the deck origin at the horizons (its height about any level)."""
        raise NotImplementedError

    def _mean(self) -> np.ndarray:
        """(W, 3) the resting deck's origin height (the channels' level), roll and pitch (rad)."""
        return np.zeros((self.n_worlds, 3))

    def mean_height(self, points_deck_xy: Any) -> np.ndarray:
        """(W, N) the height (m, world z) of the resting deck at the points, as the predictor knows it:
        forecast heave plus this is the deck's height."""
        p = _points(points_deck_xy)
        mean = self._mean()
        mr, mp = mean[:, None, 1], mean[:, None, 2]
        return (
            self._rest_height()[:, None]
            + mean[:, None, 0]
            - np.sin(mp) * p[None, :, 0]
            + np.cos(mp) * np.sin(mr) * p[None, :, 1]
        )

    def _rest_height(self) -> np.ndarray:
        return np.zeros(self.n_worlds)

    def forecast(self, points_deck_xy: Any, horizons_s: Any) -> np.ndarray:
        """Heave, heave rate, roll and pitch at deck points over horizons from now.

        Args:
            points_deck_xy: (N, 2) deck coordinates, m.
            horizons_s: (H,) horizons from the simulator's current time, s, in (0, max_horizon_s].

        Returns:
            (W, N, H, 4) float64, :data:`FORECAST_NAMES`: heave about the mean deck height at the
            point (m), heave rate (m/s), roll and pitch (rad).

        Raises:
            ConfigError: for a horizon <= 0 or beyond ``max_horizon_s``.
            ValueError: for points not shaped (N, 2).
        """
        p = _points(points_deck_xy)
        h = _horizons(horizons_s, self.max_horizon_s)
        return point_motion(self._channels(h), self._mean(), p, np.zeros(3))

    def quiescence(
        self, points_deck_xy: Any, window_s: float, *, step_s: float = 1.0, limits: DeckMotionLimits | None = None
    ) -> np.ndarray:
        """The quiescence index over the next ``window_s`` at each point (see the module docstring).

        Args:
            points_deck_xy: (N, 2) deck coordinates, m.
            window_s: the window, s, in (0, max_horizon_s].
            step_s: spacing of the forecast over the window, s (> 0).
            limits: the deck limits (default STANAG 4154's).

        Returns:
            (W, N): ``max`` over roll, pitch and heave rate of (RMS over the window / limit);
            ``<= 1`` is quiet.
        """
        window = v.positive("window_s", window_s)
        step = v.positive("step_s", step_s)
        if window > self.max_horizon_s:
            raise ConfigError(f"window_s: expected a window in (0, {self.max_horizon_s:g}] s, got {window_s!r}")
        n = max(1, math.ceil(window / step - 1e-9))
        h = np.minimum(np.arange(1, n + 1) * step, window)
        f = self.forecast(points_deck_xy, h)
        lim = (limits or DeckMotionLimits()).as_array()[1:]
        rms = np.sqrt(np.mean(f[..., 1:] ** 2, axis=2))  # (W, N, 3)
        return np.max(rms / lim, axis=-1)


class OraclePredictor(DeckPredictor):
    """The true future deck of each world's sea realisation (information class ``"oracle"``).

    It reads the simulator at each :meth:`forecast` (the realisation's phasors at the current time),
    so :meth:`observe` only keeps the simulator; its heave is about the deck's resting height.

    Args:
        sim: the simulator to read.
        decision_period_s: the decision period, s (kept for the shared interface).
    """

    information = INFORMATION["oracle"]

    def __init__(self, sim: SwarmSimulator, decision_period_s: float = 0.1) -> None:
        super().__init__(sim.n_worlds, decision_period_s)
        self._sim = sim

    def reset(self, sim: SwarmSimulator, worlds: np.ndarray | None = None) -> None:
        """Read ``sim`` from now on (nothing to fit)."""
        self._sim = sim

    def observe(self, sim: SwarmSimulator) -> None:
        """Read ``sim`` from now on (nothing to fit)."""
        self._sim = sim

    def _channels(self, horizons: np.ndarray) -> np.ndarray:
        return deck_motion_at(self._sim, horizons)

    def _rest_height(self) -> np.ndarray:
        wa = self._sim.world
        return wa.deck_origin[:, 2] + wa.deck_velocity[:, 2] * self._sim.time


class HistoryPredictor(DeckPredictor):
    """Autoregressive deck-motion predictor fitted online on the sensed deck history (``"deck history"``).

    Args:
        n_worlds: W.
        decision_period_s: the time between :meth:`observe` calls, s.
        order: p, the AR order per channel (samples), in [2, 60].
        sample_period_s: Ts, the AR's sample spacing, s; rounded to a whole number of decision periods.
        memory_s: the forgetting time constant of the weighted least squares, s (> 0).
        refit_period_s: how often the normal equations are solved, s (rounded up to whole samples).
        warmup_s: seconds of the ship's motion log fitted at reset (0: start empty).
        ridge: Tikhonov regularisation relative to the normal matrix's mean diagonal (>= 0);
            ``None``: 1e-6 on the true deck (no deck sensing), 1e-3 on a sensed one, whose slowly
            varying attitude bias is not white noise and is amplified by a lightly regularised fit
            (chosen on sea_state_4: ``benchmarks/deck_prediction.py``).
        max_horizon_s: the longest forecast horizon, s.
        age_s: (6,) how old each sensed channel is when observed, s; ``None``: from the scenario
            at :meth:`reset` (one control step plus the deck sensing's delays; 0 without deck sensing).
        noise_std: (6,) the error on each sensed channel (m, rad, m/s, rad/s); ``None``: the
            scenario's deck sensing, white noise and initial bias (0 without it). Its variance,
            times the weight of the data, is added to the normal matrix's diagonal (the expected
            effect of that noise on the regressors), so that a model fitted on the clean warm-up
            history does not amplify the errors of the sensed samples that follow.
    """

    information = INFORMATION["history"]

    def __init__(
        self,
        n_worlds: int,
        decision_period_s: float = 0.1,
        *,
        order: int = 20,
        sample_period_s: float = 0.5,
        memory_s: float = 120.0,
        refit_period_s: float = 5.0,
        warmup_s: float = 300.0,
        ridge: float | None = None,
        max_horizon_s: float = 12.0,
        age_s: np.ndarray | None = None,
        noise_std: np.ndarray | None = None,
    ) -> None:
        super().__init__(n_worlds, decision_period_s)
        self.order = v.positive_int("order", order)
        if not 2 <= self.order <= 60:
            raise ConfigError(f"order: expected an integer in [2, 60], got {order!r}")
        v.positive("sample_period_s", sample_period_s)
        self.lag = max(1, round(sample_period_s / self.decision_period_s))  # decision periods per sample
        self.sample_period_s = self.lag * self.decision_period_s
        self.memory_s = v.positive("memory_s", memory_s)
        self.refit_every = max(1, math.ceil(v.positive("refit_period_s", refit_period_s) / self.sample_period_s - 1e-9))
        self.warmup_s = v.non_negative("warmup_s", warmup_s)
        self._fixed_ridge = None if ridge is None else v.non_negative("ridge", ridge)
        self.ridge = RIDGE_EXACT if ridge is None else self._fixed_ridge
        self.max_horizon_s = v.positive("max_horizon_s", max_horizon_s)
        self._fixed_age = None if age_s is None else v.float_array("age_s", age_s, (6,))
        self.age_s = np.zeros(6) if self._fixed_age is None else self._fixed_age
        self._fixed_noise = None if noise_std is None else v.float_array("noise_std", noise_std, (6,))
        self.noise_std = np.zeros(6) if self._fixed_noise is None else self._fixed_noise
        self.forgetting = math.exp(-self.sample_period_s / self.memory_s)
        w, c, p = self.n_worlds, len(CHANNELS), self.order
        # the ring of decision-rate samples: anchors up to lag - 1 periods back, then p - 1 lags
        self.ring_length = p * self.lag + self.lag + 2
        self._ring = np.zeros((w, self.ring_length, c))
        self._head = 0  # ring index of the latest sample (shared: every world gets one per observe)
        self._calls = 0
        self._offset = np.zeros((w, c))  # subtracted from every sample: keeps the normal equations scaled
        self._normal = np.zeros((w, c, p + 2, p + 2))  # Σ λ^age z zᵀ, z = (x[n-1..n-p], 1, x[n])
        self.coefficients = np.zeros((w, c, p + 1))  # (a_1..a_p, c) per world and channel
        # horizons are counted from the sample's time: up to a second of sensing age on top
        self.max_steps = math.ceil((self.max_horizon_s + 1.0) / self.sample_period_s) + 1
        self._gains = np.zeros((w, c, self.max_steps + 1, p + 1))  # x̂[n+m] = G_m · (x[n..n-p+1], 1)
        self._gains[:, :, 0, 0] = 1.0

    # ------------------------------------------------------------------ data in
    def _regressor(self, ring: np.ndarray, anchor: int) -> np.ndarray:
        """(W, C, p + 1): (x[anchor], x[anchor - L], ..., x[anchor - (p-1) L], 1) from a ring (W, R, C)."""
        idx = (anchor - self.lag * np.arange(self.order)) % ring.shape[1]
        out = np.ones((ring.shape[0], ring.shape[2], self.order + 1))
        out[..., : self.order] = np.moveaxis(ring[:, idx, :], 1, 2)
        return out

    def reset(self, sim: SwarmSimulator, worlds: np.ndarray | None = None) -> None:
        """Fit the worlds ``sim`` has just reset on their preceding ``warmup_s`` of deck motion.

        The warm-up history is the world's true deck motion (the ship's log), read from the sea
        realisation (:func:`deck_motion_at`); the ring of recent samples is filled from it too, so
        the first :meth:`observe` continues it.
        """
        if sim.n_worlds != self.n_worlds:
            raise ValueError(f"sim: expected a simulator of {self.n_worlds} worlds, got {sim.n_worlds}")
        idx = sim.world_indices(worlds)
        if idx.size == 0:
            return
        if self._fixed_age is None:
            self.age_s = _sensing_age(sim)
        if self._fixed_noise is None:
            self.noise_std = _sensing_noise(sim)
        if self._fixed_ridge is None:
            self.ridge = RIDGE_SENSED if sim.scenario.deck_sensing.enabled else RIDGE_EXACT
        dp, p = self.decision_period_s, self.order
        # the ring: the last ring_length decision periods, the latest at the head, each channel as
        # old as observe will see it
        back = np.arange(self.ring_length - 1, -1, -1) * dp  # oldest first
        recent = self._logged(sim, -back, idx)  # (W', R, C)
        n_rows = int(self.warmup_s / self.sample_period_s + 1e-9)
        history = None
        if n_rows >= p + 1:
            history = self._logged(sim, -np.arange(n_rows + p - 1, -1, -1) * self.sample_period_s, idx)
        offset = (recent if history is None else history).mean(axis=1)
        self._offset[idx] = offset
        ring_order = (self._head - np.arange(self.ring_length - 1, -1, -1)) % self.ring_length
        ring = self._ring[idx]
        ring[:, ring_order, :] = recent - offset[:, None, :]
        self._ring[idx] = ring
        normal = np.zeros((len(idx), len(CHANNELS), p + 2, p + 2))
        if history is not None:
            x = history - offset[:, None, :]  # (W', n_rows + p, C), oldest first
            weights = self.forgetting ** np.arange(n_rows - 1, -1, -1)  # the newest row weighs 1
            chunk = 64
            for start in range(0, n_rows, chunk):  # chunks of rows keep the regressors small
                rows = np.arange(start, min(start + chunk, n_rows))
                z = np.ones((len(idx), len(CHANNELS), rows.size, p + 2))
                lags = rows[:, None] + p - 1 - np.arange(p)[None, :]  # x[n-1..n-p] for target n = row + p
                z[..., :p] = np.moveaxis(x[:, lags, :], 3, 1)
                z[..., p + 1] = np.moveaxis(x[:, rows + p, :], 2, 1)
                normal += np.einsum("r,wcri,wcrj->wcij", weights[rows], z, z)
        self._normal[idx] = normal
        self._refit(idx)

    def _logged(self, sim: SwarmSimulator, offsets_s: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """(W', T, C) the true deck channels at ``offsets_s`` from now, each as old as its sensed channel."""
        out = np.empty((len(idx), offsets_s.size, len(CHANNELS)))
        for age in np.unique(self.age_s):
            cols = self.age_s == age
            out[..., cols] = deck_motion_at(sim, offsets_s - age, idx)[..., cols]
        return out + _level(sim, idx)[:, None, :]

    def observe(self, sim: SwarmSimulator) -> None:
        """Append the sensed deck pose; every sample period update the fit, every refit period solve it."""
        pose = sim.measured_deck
        if pose.shape[0] != self.n_worlds:
            raise ValueError(f"sim: expected a simulator of {self.n_worlds} worlds, got {pose.shape[0]}")
        self._head = (self._head + 1) % self.ring_length
        self._ring[:, self._head, :] = pose[:, _POSE_COLUMNS] - self._offset
        self._calls += 1
        if self._calls % self.lag:
            return
        # one regression row per channel: target the latest sample, regressors the p before it
        z = np.empty((self.n_worlds, len(CHANNELS), self.order + 2))
        z[..., : self.order + 1] = self._regressor(self._ring, self._head - self.lag)
        z[..., self.order + 1] = self._ring[:, self._head, :]
        _update_normal(self._normal, z, self.forgetting)
        if (self._calls // self.lag) % self.refit_every == 0:
            self._refit(None)

    def _refit(self, worlds: np.ndarray | None) -> None:
        """Solve the weighted normal equations and compute the multi-step gains."""
        idx = slice(None) if worlds is None else worlds
        p = self.order
        normal = self._normal[idx]
        a_mat = normal[..., : p + 1, : p + 1].copy()
        rhs = normal[..., : p + 1, p + 1]
        scale = np.trace(a_mat[..., :p, :p], axis1=-2, axis2=-1) / p
        diag = np.arange(p + 1)
        # a world with no data yet (scale 0) gets the identity: coefficients 0, forecast = offset
        a_mat[..., diag, diag] += (self.ridge * scale + (scale <= 0))[..., None]
        weight = normal[..., p, p]  # Σλ: the data's weight
        a_mat[..., diag[:p], diag[:p]] += (weight * self.noise_std**2)[..., None]
        coef = np.linalg.solve(a_mat, rhs[..., None])[..., 0]
        self.coefficients[idx] = coef
        self._gains[idx] = _multistep_gains(coef, self.max_steps)

    # ---------------------------------------------------------------- forecast
    def _channels(self, horizons: np.ndarray) -> np.ndarray:
        # horizons from the sample's time, between two decision-grid points: the blend of the two
        # forecasts (from anchors one period apart) also averages some of the sensed samples' noise
        tau = (horizons[None, :] + self.age_s[:, None]) / self.decision_period_s  # (C, H), periods
        k_lo = np.floor(tau + 1e-9).astype(np.int64)
        frac = np.clip(tau - k_lo, 0.0, 1.0).T[None]  # (1, H, C)
        lo = np.empty((self.n_worlds, horizons.size, len(CHANNELS)))
        _forecast_channels(self._ring, self._head, self._gains, k_lo, self.lag, self.order, lo)
        if np.any(frac > 0):
            hi = np.empty_like(lo)
            _forecast_channels(self._ring, self._head, self._gains, k_lo + 1, self.lag, self.order, hi)
            lo += frac * (hi - lo)
        return lo + self._offset[:, None, :]

    def _mean(self) -> np.ndarray:
        """(W, 3) the weighted mean height, roll and pitch of the fitted history."""
        p = self.order
        n = self._normal[:, :3, p, p]
        mean = np.where(n > 0, self._normal[:, :3, p, p + 1] / np.where(n > 0, n, 1.0), 0.0)
        return mean + self._offset[:, :3]


def _multistep_gains(coef: np.ndarray, steps: int) -> np.ndarray:
    """(..., steps + 1, p + 1) gains G_m with x̂[n+m] = G_m · (x[n], ..., x[n-p+1], 1), G_0 = e_0.

    The iterated AR forecast written on the known samples: ``G_m = Σ_j a_j G_{m-j} + c e_const``, with
    ``G_k = e_{-k}`` (the known sample x[n+k]) for ``k <= 0``.
    """
    flat = np.ascontiguousarray(coef.reshape(-1, coef.shape[-1]))
    out = np.empty((flat.shape[0], steps + 1, coef.shape[-1]))
    _gains_kernel(flat, steps, out)
    return out.reshape(*coef.shape[:-1], steps + 1, coef.shape[-1])


@nb.njit(cache=True, nogil=True)
def _gains_kernel(coef: np.ndarray, steps: int, out: np.ndarray) -> None:  # pragma: no cover - compiled
    q = coef.shape[1]
    p = q - 1
    table = np.zeros((p + steps, q))  # G_k at row k + p - 1, k = -(p-1) .. steps
    for b in range(coef.shape[0]):
        table[:] = 0.0
        for k in range(p):
            table[k, p - 1 - k] = 1.0
        for m in range(1, steps + 1):
            row = m + p - 1
            for col in range(q):
                acc = 0.0
                for j in range(1, p + 1):
                    acc += coef[b, j - 1] * table[row - j, col]
                table[row, col] = acc
            table[row, p] += coef[b, p]
        out[b] = table[p - 1 :]


@nb.njit(cache=True, nogil=True)
def _update_normal(normal: np.ndarray, z: np.ndarray, forgetting: float) -> None:  # pragma: no cover
    """``normal = λ normal + z zᵀ`` per world and channel, in place: (W, C, q, q), z (W, C, q)."""
    for w in range(normal.shape[0]):
        for c in range(normal.shape[1]):
            for i in range(normal.shape[2]):
                zi = z[w, c, i]
                for j in range(normal.shape[3]):
                    normal[w, c, i, j] = forgetting * normal[w, c, i, j] + zi * z[w, c, j]


@nb.njit(cache=True, nogil=True)
def _forecast_channels(
    ring: np.ndarray, head: int, gains: np.ndarray, k: np.ndarray, lag: int, order: int, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """out (W, H, C): G_m · (x[anchor], x[anchor - L], ..., 1) for k[c, h] decision periods ahead,
    ``m = ceil(k/L)`` samples from the anchor ``m L - k`` periods back; ring (W, R, C), gains (W, C, M, p + 1)."""
    n_ring = ring.shape[1]
    for w in range(ring.shape[0]):
        for c in range(ring.shape[2]):
            for h in range(k.shape[1]):
                kk = k[c, h]
                m = (kk + lag - 1) // lag
                anchor = head - (m * lag - kk)
                acc = gains[w, c, m, order]
                for i in range(order):
                    j = (anchor - lag * i) % n_ring
                    if j < 0:
                        j += n_ring
                    acc += gains[w, c, m, i] * ring[w, j, c]
                out[w, h, c] = acc


def _level(sim: SwarmSimulator, worlds: np.ndarray) -> np.ndarray:
    """(W', 6) what :func:`deck_motion_at` leaves out of the sensed channels: the origin's resting height."""
    out = np.zeros((len(worlds), len(CHANNELS)))
    wa = sim.world
    out[:, 0] = wa.deck_origin[worlds, 2] + wa.deck_velocity[worlds, 2] * sim.time[worlds]
    out[:, 3] = wa.deck_velocity[worlds, 2]
    return out


def _sensing_age(sim: SwarmSimulator) -> np.ndarray:
    """(6,) age of each sensed channel when observed after a step: the pose is sensed at the start of
    the step (one control period) and published ``delay_s`` late; the truth (no deck sensing) is current."""
    sensing = sim.scenario.deck_sensing
    if not sensing.enabled:
        return np.zeros(len(CHANNELS))
    dt = sim.dt
    pos = sensing.position.delay_steps(dt) * dt
    vel = sensing.velocity.delay_steps(dt) * dt
    att = sensing.attitude.delay_steps(dt) * dt
    rate = sensing.rates.delay_steps(dt) * dt
    return dt + np.array([pos, att, att, vel, rate, rate])


def _sensing_noise(sim: SwarmSimulator) -> np.ndarray:
    """(6,) the error of each sensed channel the fit should not trust, RMS: the white noise and the
    initial bias together (0 without deck sensing). A bias that wanders over tens of seconds is not
    white, but to an AR fitted on the clean warm-up it is a perturbation off the motion's subspace,
    which an unregularised fit amplifies (sea state 3's roll, 0.16 deg RMS, under a 0.2 deg bias)."""
    sensing = sim.scenario.deck_sensing
    if not sensing.enabled:
        return np.zeros(len(CHANNELS))

    def pick(values: float | tuple[float, ...], i: int) -> float:
        if not isinstance(values, tuple):
            return float(values)
        return float(values[i] if len(values) > i else values[0])

    out = np.zeros(len(CHANNELS))
    for field in ("noise_std", "initial_bias_std"):
        pos, vel = getattr(sensing.position, field), getattr(sensing.velocity, field)
        att, rate = getattr(sensing.attitude, field), getattr(sensing.rates, field)
        picked = [pick(pos, 2), pick(att, 0), pick(att, 1), pick(vel, 2), pick(rate, 0), pick(rate, 1)]
        out += np.square(picked)
    return np.sqrt(out)


def make_predictor(kind: str, sim: SwarmSimulator, decision_period_s: float = 0.1, **options: Any) -> DeckPredictor:
    """A predictor of ``kind`` (``"history"`` or ``"oracle"``) for ``sim``, reset on its current episodes.

    Args:
        kind: one of :data:`PREDICTOR_KINDS`.
        sim: the simulator.
        decision_period_s: the time between :meth:`DeckPredictor.observe` calls, s.
        **options: :class:`HistoryPredictor` keywords (``order``, ``memory_s``...).

    Raises:
        ConfigError: for an unknown kind.
        TypeError: for options the kind does not take.
    """
    v.one_of("kind", kind, PREDICTOR_KINDS)
    predictor: DeckPredictor
    if kind == "oracle":
        if options:
            raise TypeError(f"make_predictor: the oracle takes no options, got {sorted(options)}")
        predictor = OraclePredictor(sim, decision_period_s)
    else:
        predictor = HistoryPredictor(sim.n_worlds, decision_period_s, **options)
    predictor.reset(sim)
    return predictor
