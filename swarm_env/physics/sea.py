"""The irregular sea and the ship's response: wave spectrum → random-phase components → RAOs → heave, roll, pitch.

Model
-----
*Sea.* The wave elevation is a one-sided spectrum ``S(ω)`` (m² s/rad) of deep-water waves, either
the ITTC two-parameter (Bretschneider / modified Pierson-Moskowitz) spectrum from the significant
wave height ``Hs`` and the peak period ``Tp``,

    S_PM(ω) = (5/16) Hs² ωp⁴ ω⁻⁵ exp(-5/4 (ωp/ω)⁴),    ωp = 2π/Tp,

(ITTC 1978; Fossen's MSS ``waveSpectrum.m`` writes it as ``A ω⁻⁵ exp(-B ω⁻⁴)`` with
``A = 487 Hs²/T0⁴``, ``B = 1949/T0⁴``: the same, rounded), or JONSWAP (Hasselmann et al. 1973,
as in DNV-RP-C205 §3.5.5),

    S_J(ω) = S_PM(ω) γ^exp(-(ω-ωp)²/(2σ²ωp²)) / C(γ),   σ = 0.07 (ω ≤ ωp), 0.09 (ω > ωp),

with the peak factor ``γ`` and ``C(γ)`` computed by quadrature so that ``m0 = Hs²/16`` exactly
(DNV's ``1/C ≈ 1 - 0.287 ln γ`` is within 2 % of it for γ <= 7). Both have ``m0 = ∫S dω = Hs²/16``.
Waves are long-crested from one heading, or spread as ``D(θ) ∝ cos^{2s}(θ - θ0)``,
``|θ - θ0| < π/2`` (DNV-RP-C205 §3.5.8 with ``n = 2s``).

*Headings* are relative to the ship, in the deck frame of :mod:`swarm_env.physics.deck`
(x = bow, the direction of travel; y = port; z up): a wave of heading β travels along
``(cos β, sin β)``, so 0 = following seas (from astern), 180° = head seas (from ahead), **90° =
beam seas from starboard** (travelling towards port), 270° = beam seas from port.

*Realisation.* Per episode, ``K`` components (``n_components``) of equal energy ``m0/K``: the
band ``[0, cutoff_ratio ωp]`` is cut into ``K`` intervals of equal spectral energy and component
``k`` takes the frequency at a uniformly drawn energy quantile inside its interval (stratified
sampling), with amplitude ``a = sqrt(2 m0_band/K)``, a uniform phase ``ε`` and, if spread, a
direction drawn from ``D``. The frequencies are therefore on no common grid and the record does
not repeat (a harmonic grid ``n Δω`` repeats after ``2π/Δω``: 104 s for 64 components over
sea state 3's band); and the expected variance of any linear response equals its spectral
moment over the band, ``∫|RAO|² S dω``, exactly. All draws come from the caller's ``numpy.random.Generator``, in a fixed
order (interval quantiles, phases, direction quantiles: stratified too, in a random order), whether
or not spreading is on.

*Encounter.* A ship at speed ``U`` meets a wave of frequency ω, wavenumber ``k = ω²/g`` and
heading β at ``ωe = ω - k U cos β``. In following and quartering seas ``ωe`` goes through zero and
becomes negative for waves slower than the ship: such a component is kept as it is — its phasor
simply turns backwards — and the responses use ``H(-ωe) = conj(H(ωe))`` (true of any real
system), so value and rate stay exact; a component with ``ωe ≈ 0`` is a slowly varying offset
(the ship riding with the wave).

*Ship response* at the centre of rotation, in the deck's signs (heave up; roll positive when the
port side rises; pitch positive when the bow goes down), per unit wave amplitude. Either a table
(CSV, see :func:`load_rao_table`) or the built-in ``second_order`` model: the quasi-static
Froude-Krylov response of the waterplane (:func:`froude_krylov_static`: the hydrostatic balance of
the undisturbed wave elevation over a waterplane of length L, beam B and waterplane coefficient
Cw, with the Smith factor ``e^{-kd}`` for the pressure's decay with depth; for a box waterplane
these are the functions of Jensen, Mansour and Olsen 2004, "Estimation of ship motions using
closed-form expressions", Ocean Eng. 31, 61-85), which tends to the elevation, ``-∂ζ/∂x`` (pitch)
and ``+∂ζ/∂y`` (roll) for waves long against the ship, through one second-order system per
degree of freedom in encounter frequency,

    H(ωe) = 1 / (1 - r² + 2iζr),   r = ωe/ωn,   ωn = 2π/Tn.

Complex amplitudes follow ``x(t) = Re(c e^{iωe t})``: a response phase is a lead over the wave
elevation at the centre of rotation. Long-crested head or following seas excite no roll.

Defaults (a frigate of the FFG-7 class's size): waterline length 124 m and beam 13.7 m (the
class's published particulars: 408 ft waterline, 45 ft beam); waterplane coefficient 0.75 and a
mean section draught of 3 m (a hull draught of about 4.5 m times Cb/Cw ≈ 0.48/0.75; assumed
values typical of frigates); roll natural period 10 s (the IMO Intact Stability Code's / Weiss
formula ``T = 2CB/sqrt(GM)`` with ``C ≈ 0.39`` for these proportions gives 10 s at
``GM ≈ 1.1 m``); roll damping ratio 0.08 (light: typical of a hull with bilge keels; ITTC
procedure 7.5-02-07-04.5 estimates it for a given hull); heave and pitch natural periods 5 s (the
hydrostatic period ``2π sqrt((1 + a) Cb T/(Cw g))`` is 4.8 s with added mass ``a = 1``,
``Cb = 0.48``, ``Cw = 0.75``, ``T = 4.5 m``), damping ratios 0.35 and 0.40 (heavy: heave and pitch of a ship are
strongly damped by wave radiation, so their resonance peaks are low). These are representative
values, not one ship's measured data: users with data load a table. With them, Bales' sea state 5
from 150° at 5 m/s gives RMS heave 0.39 m, roll 1.0°, pitch 1.0° (:func:`response_moments`).

*Sea states* (Bales 1983, "Designing ships to the natural environment", Naval Engineers J. 95(2),
North Atlantic annual occurrences, most probable modal period): :data:`BALES_NORTH_ATLANTIC`,
:func:`sea_state`. For these most probable periods ``Tp/sqrt(Hs) > 5``, where DNV-RP-C205's rule
gives ``γ = 1``, so the presets use the Pierson-Moskowitz (ITTC) spectrum.

Compiled use
------------
A world holds a phasor state ``phasor`` (2, K) = ``(cos, sin)`` of ``ωe t + ε`` and the
coefficients ``coef`` (:data:`N_SEA_COEF`, K) of its episode's realisation, both from
:meth:`SeaRealisation.kernel_arrays`. Each physics sub-step, :func:`sea_motion_advance` returns the
heave, roll, pitch and their rates at the current time and turns every phasor by the precomputed
``(cos ωe h, sin ωe h)``: no sin/cos in the step. Renormalisation is never needed: the modulus drifts by
about 5e-17 per rotation, so after 300 s at 0.001 s steps (3·10⁵ rotations) the phasors differ
from direct evaluation by about 2e-11 (see the tests).
"""

from __future__ import annotations

import csv
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numba as nb
import numpy as np
from scipy import integrate

from swarm_env import validation as v
from swarm_env.errors import ConfigError

__all__ = [
    "BALES_NORTH_ATLANTIC",
    "COEF_COS",
    "COEF_ELEVATION",
    "COEF_OMEGA",
    "COEF_SIN",
    "EXAMPLE_RAO_FILE",
    "GRAVITY",
    "MOTION_NAMES",
    "N_SEA_COEF",
    "RAO_CSV_COLUMNS",
    "BalesSeaState",
    "RaoTable",
    "SeaConfig",
    "SeaRealisation",
    "ShipResponseConfig",
    "advance_record",
    "dnv_peak_factor",
    "evaluate",
    "froude_krylov_static",
    "jonswap",
    "load_rao_table",
    "pierson_moskowitz",
    "realise",
    "response_moments",
    "sea_advance",
    "sea_advance_motion",
    "sea_elevation",
    "sea_motion",
    "sea_motion_advance",
    "sea_motion_advance_worlds",
    "sea_motion_at",
    "sea_state",
    "spectral_moment",
]

#: Gravitational acceleration of the wave dispersion relation k = ω²/g, m/s² (the value of Table I).
GRAVITY = 9.81

#: Order of the six values returned by the compiled kernels.
MOTION_NAMES = ("heave", "roll", "pitch", "heave_rate", "roll_rate", "pitch_rate")

# Rows of a world's coefficient array (N_SEA_COEF, K): rows 0-2 the real and rows 3-5 the imaginary
# parts of the heave (m), roll (rad) and pitch (rad) amplitudes, then ωe, cos(ωe h), sin(ωe h) and the
# wave amplitude (m).
_RE, _IM = 0, 3
COEF_OMEGA = 6
COEF_COS = 7
COEF_SIN = 8
COEF_ELEVATION = 9
N_SEA_COEF = 10

_SIGMA_LOW, _SIGMA_HIGH = 0.07, 0.09
_SPECTRA = ("pierson_moskowitz", "jonswap")
_MODELS = ("second_order", "table")

#: The example RAO table shipped with the package (the default frigate's second-order model, tabulated).
EXAMPLE_RAO_FILE = Path(__file__).parent / "data" / "example_rao.csv"

#: Header of an RAO table: wave frequency, heading, then amplitude and phase per degree of freedom.
RAO_CSV_COLUMNS = (
    "omega_rad_s",
    "heading_deg",
    "heave_amp_m_per_m",
    "heave_phase_deg",
    "roll_amp_deg_per_m",
    "roll_phase_deg",
    "pitch_amp_deg_per_m",
    "pitch_phase_deg",
)


# --------------------------------------------------------------------------------------------------
# Spectra


def pierson_moskowitz(omega: np.ndarray | float, hs: float, tp: float) -> np.ndarray:
    """The ITTC two-parameter (modified Pierson-Moskowitz, Bretschneider) wave spectrum.

    ``S(ω) = (5/16) Hs² ωp⁴ ω⁻⁵ exp(-5/4 (ωp/ω)⁴)``, ``ωp = 2π/Tp``; ``m0 = Hs²/16`` (ITTC 1978).

    Args:
        omega: wave frequencies, rad/s, any shape (values <= 0 give 0).
        hs: significant wave height, m.
        tp: peak (modal) period, s.

    Returns:
        Spectral density, m² s/rad, of ``omega``'s shape.
    """
    w = np.asarray(omega, dtype=np.float64)
    wp = 2.0 * math.pi / tp
    out = np.zeros_like(w)
    pos = w > 0
    x = wp / w[pos]
    out[pos] = (5.0 / 16.0) * hs * hs / wp * x**5 * np.exp(-1.25 * x**4)
    return out


def _peak_shape(x: np.ndarray, gamma: float) -> np.ndarray:
    sigma = np.where(x <= 1.0, _SIGMA_LOW, _SIGMA_HIGH)
    return np.power(gamma, np.exp(-((x - 1.0) ** 2) / (2.0 * sigma * sigma)))


@functools.lru_cache(maxsize=64)
def _jonswap_normalisation(gamma: float) -> float:
    """∫ S_PM γ^r dω / ∫ S_PM dω, in the frequency ratio x = ω/ωp (it depends on γ only)."""

    def density(x: float) -> float:
        xa = np.array([x])
        return float(16.0 * pierson_moskowitz(xa, 1.0, 2.0 * math.pi)[0] * _peak_shape(xa, gamma)[0])

    parts = [integrate.quad(density, a, b, limit=200, epsabs=1e-13, epsrel=1e-12)[0] for a, b in _QUAD_PIECES]
    return float(sum(parts))


_QUAD_PIECES = ((0.3, 0.8), (0.8, 1.0), (1.0, 1.3), (1.3, 3.0), (3.0, 30.0), (30.0, np.inf))


def jonswap(omega: np.ndarray | float, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """The JONSWAP wave spectrum, normalised so that ``m0 = Hs²/16`` exactly.

    ``S(ω) = S_PM(ω) γ^exp(-(ω-ωp)²/(2σ²ωp²)) / C(γ)`` with σ = 0.07 below the peak and 0.09
    above (Hasselmann et al. 1973; DNV-RP-C205 §3.5.5); ``γ = 1`` is the Pierson-Moskowitz spectrum.

    Args:
        omega: wave frequencies, rad/s, any shape.
        hs: significant wave height, m.
        tp: peak period, s.
        gamma: peak enhancement factor, 1 <= γ <= 7 (3.3: the JONSWAP mean).

    Returns:
        Spectral density, m² s/rad, of ``omega``'s shape.
    """
    w = np.asarray(omega, dtype=np.float64)
    base = pierson_moskowitz(w, hs, tp)
    if gamma == 1.0:
        return base
    wp = 2.0 * math.pi / tp
    return base * _peak_shape(w / wp, gamma) / _jonswap_normalisation(float(gamma))


def dnv_peak_factor(hs: float, tp: float) -> float:
    """DNV-RP-C205's JONSWAP peak factor for a sea state: 5 for ``Tp/√Hs <= 3.6``, 1 for ``>= 5``,
    ``exp(5.75 - 1.15 Tp/√Hs)`` between (Hs in m, Tp in s)."""
    r = tp / math.sqrt(hs)
    if r <= 3.6:
        return 5.0
    if r >= 5.0:
        return 1.0
    return math.exp(5.75 - 1.15 * r)


# --------------------------------------------------------------------------------------------------
# Sea states


class BalesSeaState(NamedTuple):
    """One row of Bales' (1983) North Atlantic sea-state table.

    Attributes:
        sea_state: sea state number.
        hs_range: significant wave height range, m.
        hs: mean significant wave height, m.
        wind_range_kn: sustained wind speed range at 19.5 m, knots.
        wind_kn: mean wind speed at 19.5 m, knots.
        probability_percent: annual probability of the sea state, %.
        tp_range: modal period range (5th to 95th percentile), s.
        tp: most probable modal (peak) period, s.
    """

    sea_state: int
    hs_range: tuple[float, float]
    hs: float
    wind_range_kn: tuple[float, float]
    wind_kn: float
    probability_percent: float
    tp_range: tuple[float, float]
    tp: float


#: Bales (1983), open-ocean annual sea-state occurrences in the North Atlantic, sea states 2-8.
BALES_NORTH_ATLANTIC: dict[int, BalesSeaState] = {
    row.sea_state: row
    for row in (
        BalesSeaState(2, (0.1, 0.5), 0.3, (7, 10), 8.5, 7.2, (3.3, 12.8), 7.5),
        BalesSeaState(3, (0.5, 1.25), 0.88, (11, 16), 13.5, 22.4, (5.0, 14.8), 7.5),
        BalesSeaState(4, (1.25, 2.5), 1.88, (17, 21), 19.0, 28.7, (6.1, 15.2), 8.8),
        BalesSeaState(5, (2.5, 4.0), 3.25, (22, 27), 24.5, 15.5, (8.3, 15.5), 9.7),
        BalesSeaState(6, (4.0, 6.0), 5.0, (28, 47), 37.5, 18.7, (9.8, 16.2), 12.4),
        BalesSeaState(7, (6.0, 9.0), 7.5, (48, 55), 51.5, 6.1, (11.8, 18.5), 15.0),
        BalesSeaState(8, (9.0, 14.0), 11.5, (56, 63), 59.5, 1.2, (14.2, 18.6), 16.4),
    )
}


@dataclass(frozen=True)
class SeaConfig:
    """An irregular sea: spectrum, heading, spreading and its realisation as ``n_components`` waves.

    Off by default; :func:`sea_state` gives Bales' presets.

    Attributes:
        enabled: whether the sea moves the ship (off: :func:`realise` gives no components).
        spectrum: ``"pierson_moskowitz"`` (ITTC) or ``"jonswap"``.
        significant_wave_height: Hs, m, in (0, 20].
        peak_period: Tp, s, in [2, 30].
        peak_factor: JONSWAP's γ in [1, 7] (only used by ``"jonswap"``).
        n_components: K, waves per episode, in [1, 4096].
        wave_heading_deg: mean heading relative to the ship, deg, in [0, 360): 180 head seas,
            90 beam seas from starboard, 0 following.
        spreading_exponent: s of the cos^{2s} spreading, in [0, 100]; 0 = long-crested.
        cutoff_ratio: the realised band is ``[0, cutoff_ratio · ωp]``, in [2, 20] (at 5, 0.2 % of
            a Pierson-Moskowitz sea's energy lies above it).
    """

    enabled: bool = False
    spectrum: str = "pierson_moskowitz"
    significant_wave_height: float = 1.88
    peak_period: float = 8.8
    peak_factor: float = 3.3
    n_components: int = 64
    wave_heading_deg: float = 150.0
    spreading_exponent: float = 0.0
    cutoff_ratio: float = 5.0

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ConfigError(f"enabled: expected True or False, got {self.enabled!r}")
        v.one_of("spectrum", self.spectrum, _SPECTRA)
        v.positive("significant_wave_height", self.significant_wave_height)
        v.in_range("significant_wave_height", self.significant_wave_height, 0.0, 20.0)
        v.in_range("peak_period", self.peak_period, 2.0, 30.0)
        v.in_range("peak_factor", self.peak_factor, 1.0, 7.0)
        n = v.positive_int("n_components", self.n_components)
        if n > 4096:
            raise ConfigError(f"n_components: expected an integer in [1, 4096], got {self.n_components!r}")
        heading = v.finite("wave_heading_deg", self.wave_heading_deg)
        if not 0.0 <= heading < 360.0:
            raise ConfigError(f"wave_heading_deg: expected a value in [0, 360), got {self.wave_heading_deg!r}")
        v.in_range("spreading_exponent", self.spreading_exponent, 0.0, 100.0)
        v.in_range("cutoff_ratio", self.cutoff_ratio, 2.0, 20.0)

    @property
    def peak_frequency(self) -> float:
        """ωp = 2π/Tp, rad/s."""
        return 2.0 * math.pi / self.peak_period

    @property
    def cutoff_frequency(self) -> float:
        """Upper end of the realised band, rad/s."""
        return self.cutoff_ratio * self.peak_frequency

    @property
    def wave_heading(self) -> float:
        """Mean wave heading relative to the ship, rad."""
        return math.radians(self.wave_heading_deg)

    def density(self, omega: np.ndarray | float) -> np.ndarray:
        """The configured spectrum S(ω), m² s/rad (whole range, not cut at the band)."""
        hs, tp = self.significant_wave_height, self.peak_period
        if self.spectrum == "jonswap":
            return jonswap(omega, hs, tp, self.peak_factor)
        return pierson_moskowitz(omega, hs, tp)


def sea_state(n: int, **overrides: Any) -> SeaConfig:
    """Bales' (1983) North Atlantic sea state ``n`` (2..8) as an enabled :class:`SeaConfig`.

    The mean significant wave height and the most probable peak period, the Pierson-Moskowitz
    (ITTC) spectrum; ``overrides`` replace any other field (e.g. ``wave_heading_deg=180``).

    Raises:
        ConfigError: for a sea state not in :data:`BALES_NORTH_ATLANTIC`.
        TypeError: for an unknown field in ``overrides``.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or int(n) not in BALES_NORTH_ATLANTIC:
        raise ConfigError(f"sea state: expected one of {sorted(BALES_NORTH_ATLANTIC)}, got {n!r}")
    v.reject_unknown("sea_state", overrides, [f for f in SeaConfig.__dataclass_fields__])
    row = BALES_NORTH_ATLANTIC[int(n)]
    fields: dict[str, Any] = {
        "enabled": True,
        "spectrum": "pierson_moskowitz",
        "significant_wave_height": row.hs,
        "peak_period": row.tp,
    }
    fields.update(overrides)
    return SeaConfig(**fields)


# --------------------------------------------------------------------------------------------------
# RAO tables


@dataclass(frozen=True, eq=False)
class RaoTable:
    """Tabulated response amplitude operators on a (heading, frequency) grid.

    Interpolated bilinearly in the complex value (real and imaginary parts) over wave frequency
    and heading. Below the first frequency the first value is held; above the last the response
    is zero. A table whose headings end at 180° describes a port/starboard-symmetric ship: a
    heading β > 180° is read at 360° - β with the roll negated; otherwise the headings wrap
    from the last one to 360° = 0°.

    Attributes:
        omega: wave frequencies (F,), rad/s, increasing.
        heading_deg: headings (H,), deg, increasing from 0.
        values: complex RAOs (3, H, F): heave (m/m), roll (rad/m), pitch (rad/m), deck signs.
        source: where the table came from (a file name).
    """

    omega: np.ndarray
    heading_deg: np.ndarray
    values: np.ndarray
    source: str = ""

    @property
    def symmetric(self) -> bool:
        """Whether the headings stop at 180° (mirrored for the other side)."""
        return bool(self.heading_deg[-1] == 180.0)

    def __call__(self, omega: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """RAOs (3, K) at wave frequencies ``omega`` (K,), rad/s, and headings ``heading`` (K,), rad."""
        w = np.asarray(omega, dtype=np.float64).reshape(-1)
        h = np.mod(np.degrees(np.asarray(heading, dtype=np.float64).reshape(-1)), 360.0)
        h = np.broadcast_to(h, w.shape)
        headings = self.heading_deg
        values = self.values
        sign = np.ones(w.shape)
        if self.symmetric:
            far = h > 180.0
            h = np.where(far, 360.0 - h, h)
            sign = np.where(far, -1.0, 1.0)
        else:
            headings = np.append(headings, 360.0)
            values = np.concatenate([values, values[:, :1, :]], axis=1)
        hi = np.clip(np.searchsorted(headings, h, side="right") - 1, 0, headings.size - 2)
        th = np.clip((h - headings[hi]) / (headings[hi + 1] - headings[hi]), 0.0, 1.0)
        fi = np.clip(np.searchsorted(self.omega, w, side="right") - 1, 0, self.omega.size - 2)
        tf = np.clip((w - self.omega[fi]) / (self.omega[fi + 1] - self.omega[fi]), 0.0, 1.0)
        out = (
            values[:, hi, fi] * ((1 - th) * (1 - tf))
            + values[:, hi, fi + 1] * ((1 - th) * tf)
            + values[:, hi + 1, fi] * (th * (1 - tf))
            + values[:, hi + 1, fi + 1] * (th * tf)
        )
        out[:, w > self.omega[-1]] = 0.0
        out[1] *= sign
        return out

    @classmethod
    def from_response(
        cls,
        response: ShipResponseConfig,
        omega: np.ndarray,
        heading_deg: np.ndarray,
        ship_speed_mps: float = 0.0,
        source: str = "",
    ) -> RaoTable:
        """Tabulate a response model's RAOs on a grid of wave frequencies (F,), rad/s, and headings (H,), deg."""
        w = np.asarray(omega, dtype=np.float64)
        hd = np.asarray(heading_deg, dtype=np.float64)
        values = np.stack([response.rao(w, np.full(w.size, math.radians(h)), ship_speed_mps) for h in hd], axis=1)
        return cls(omega=w, heading_deg=hd, values=values, source=source)

    def to_csv(self, path: str | Path, comment: str = "") -> None:
        """Write the table in the format :func:`load_rao_table` reads (roll and pitch in deg/m)."""
        lines = [f"# {line}" for line in comment.splitlines()]
        lines.append(",".join(RAO_CSV_COLUMNS))
        scale = (1.0, math.degrees(1.0), math.degrees(1.0))
        for j, heading in enumerate(self.heading_deg):
            for i, w in enumerate(self.omega):
                row = [f"{w:.6g}", f"{heading:.6g}"]
                for dof in range(3):
                    c = self.values[dof, j, i]
                    row += [f"{abs(c) * scale[dof]:.6g}", f"{math.degrees(math.atan2(c.imag, c.real)):.4f}"]
                lines.append(",".join(row))
        Path(path).write_text("\n".join(lines) + "\n")


def load_rao_table(path: str | Path) -> RaoTable:
    """Read an RAO table from a CSV file.

    Format: ``#`` comment lines and blank lines are skipped; a header with exactly the columns of
    :data:`RAO_CSV_COLUMNS`; then one row per (frequency, heading): the wave (absolute) frequency
    ω in rad/s (> 0), the wave heading relative to the ship in deg (the convention of this module:
    180 head seas, 90 from starboard), and for heave, roll and pitch the amplitude per metre of
    wave amplitude (m/m, deg/m, deg/m; >= 0) and the phase in deg, a lead over the wave elevation
    at the centre of rotation: ``x(t) = A a cos(ωe t + ε + phase)``. Signs as the deck's: heave up,
    roll positive port up, pitch positive bow down (from a NED/Fossen table, whose roll is the
    same but heave and pitch are opposite, add 180° to the heave and pitch phases). The rows must
    fill a full grid of at least two frequencies and the headings must start at 0 and end at 180
    (a symmetric ship) or beyond 180 (wrapping to 360). The table is used for whatever ship speed
    it was computed at.

    Raises:
        ConfigError: one line naming the file and the first problem found.
    """
    name = str(path)
    p = Path(path)

    def fail(what: str) -> ConfigError:
        return ConfigError(f"rao_file {name}: {what}")

    try:
        text = p.read_text()
    except FileNotFoundError:
        raise fail("no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise fail(f"cannot be read ({type(exc).__name__})") from None
    header: list[str] | None = None
    rows: list[list[float]] = []
    for number, fields in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in fields]
        if not cells or all(c == "" for c in cells) or cells[0].startswith("#"):
            continue
        if header is None:
            header = [c.lower() for c in cells]
            if tuple(header) != RAO_CSV_COLUMNS:
                raise fail(f"line {number}: expected the header {','.join(RAO_CSV_COLUMNS)}, got {','.join(cells)}")
            continue
        if len(cells) != len(RAO_CSV_COLUMNS):
            raise fail(f"line {number}: expected {len(RAO_CSV_COLUMNS)} values, got {len(cells)}")
        row: list[float] = []
        for column, cell in zip(RAO_CSV_COLUMNS, cells, strict=True):
            try:
                x = float(cell)
            except ValueError:
                raise fail(f"line {number}: {column} {cell!r} is not a number") from None
            if not math.isfinite(x):
                raise fail(f"line {number}: {column} must be finite, got {cell}")
            row.append(x)
        if row[0] <= 0:
            raise fail(f"line {number}: omega_rad_s must be > 0, got {row[0]:g}")
        if not 0.0 <= row[1] <= 360.0:
            raise fail(f"line {number}: heading_deg must be in [0, 360], got {row[1]:g}")
        for i in (2, 4, 6):
            if row[i] < 0:
                raise fail(f"line {number}: {RAO_CSV_COLUMNS[i]} must be >= 0, got {row[i]:g}")
        rows.append(row)
    if header is None:
        raise fail("no header and no data")
    if not rows:
        raise fail("no data rows")
    data = np.array(rows)
    if np.any(data[:, 1] == 360.0):
        data[:, 1] = np.where(data[:, 1] == 360.0, 0.0, data[:, 1])
        if np.unique(data[:, :2], axis=0).shape[0] != data.shape[0]:
            raise fail("heading 360 deg repeats heading 0 deg; give one of them")
    omegas = np.unique(data[:, 0])
    headings = np.unique(data[:, 1])
    pairs = np.unique(data[:, :2], axis=0)
    if pairs.shape[0] != data.shape[0]:
        raise fail(f"{data.shape[0] - pairs.shape[0]} duplicate (omega, heading) row(s)")
    if omegas.size < 2:
        raise fail(f"expected at least 2 frequencies, got {omegas.size}")
    if pairs.shape[0] != omegas.size * headings.size:
        raise fail(
            f"the rows do not fill a grid: {pairs.shape[0]} (omega, heading) pairs for {omegas.size} frequencies"
            f" x {headings.size} headings"
        )
    if headings[0] != 0.0 or headings[-1] < 180.0:
        raise fail(
            f"headings must run from 0 to 180 deg (symmetric ship) or beyond, got {headings[0]:g} to {headings[-1]:g}"
        )
    hi = np.searchsorted(headings, data[:, 1])
    fi = np.searchsorted(omegas, data[:, 0])
    rao = np.zeros((3, headings.size, omegas.size), dtype=np.complex128)
    scale = (1.0, math.radians(1.0), math.radians(1.0))
    for dof in range(3):
        amp = data[:, 2 + 2 * dof] * scale[dof]
        rao[dof, hi, fi] = amp * np.exp(1j * np.radians(data[:, 3 + 2 * dof]))
    for a in (omegas, headings, rao):
        a.setflags(write=False)
    return RaoTable(omega=omegas, heading_deg=headings, values=rao, source=name)


# --------------------------------------------------------------------------------------------------
# Ship response


def _sinc(u: np.ndarray) -> np.ndarray:
    """sin(u)/u."""
    return np.sinc(u / math.pi)


def _moment_shape(u: np.ndarray) -> np.ndarray:
    """3 (sin u - u cos u)/u³: the first-moment average of e^{-iκη} over a width 2u/κ, over its value at u = 0."""
    u = np.asarray(u, dtype=np.float64)
    out = np.empty_like(u)
    small = np.abs(u) < 1e-2
    us = u[small] ** 2
    out[small] = 1.0 - us / 10.0 + us * us / 280.0
    ul = u[~small]
    out[~small] = 3.0 * (np.sin(ul) - ul * np.cos(ul)) / ul**3
    return out


@functools.lru_cache(maxsize=8)
def _strips(length: float, beam: float, cw: float, n: int = 64) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre stations ξ (2n,) along the waterplane, weights (2n,) and local beams b(ξ) (2n,)."""
    x, w = np.polynomial.legendre.leggauss(n)
    half = 0.25 * length
    xi = np.concatenate([half * (x - 1.0), half * (x + 1.0)])  # two panels: b(ξ) has a kink at ξ = 0
    weights = np.concatenate([half * w, half * w])
    exponent = cw / (1.0 - cw)
    b = beam * (1.0 - np.abs(2.0 * xi / length) ** exponent)
    for a in (xi, weights, b):
        a.setflags(write=False)
    return xi, weights, b


def froude_krylov_static(
    k: np.ndarray, heading: np.ndarray, *, length: float, beam: float, draught: float, waterplane_coefficient: float
) -> np.ndarray:
    """Quasi-static heave, roll and pitch (3, K) per unit wave amplitude of a free-floating waterplane.

    The hydrostatic balance of the undisturbed wave elevation (Froude-Krylov) over a waterplane of
    local beam ``b(ξ) = B (1 - |2ξ/L|^n)``, ``n = Cw/(1 - Cw)`` (waterplane coefficient Cw), with the
    Smith factor ``e^{-kd}`` for the pressure's decay with depth: heave is the waterplane-averaged
    elevation, pitch and roll the least-squares slopes of the elevation along and across it (the
    waterplane's inertia as the restoring term). For a box (Cw → 1) these are the functions of
    Jensen, Mansour and Olsen (2004); for waves long against the ship they tend to the elevation,
    ``-∂ζ/∂x`` (pitch, bow down) and ``+∂ζ/∂y`` (roll, port up).

    Args:
        k: wavenumbers (K,), rad/m.
        heading: wave headings relative to the ship (K,), rad.
        length: waterline length L, m.
        beam: maximum waterline beam B, m.
        draught: depth of the Smith factor, m.
        waterplane_coefficient: Cw in (0.5, 1).

    Returns:
        Complex (3, K): heave (m/m), roll (rad/m), pitch (rad/m), deck signs, phases relative to the
        elevation at the waterplane's centre.
    """
    xi, wt, b = _strips(float(length), float(beam), float(waterplane_coefficient))
    kx = (k * np.cos(heading))[:, None]
    ky = (k * np.sin(heading))[:, None]
    arg = kx * xi
    along = (np.cos(arg) - 1j * np.sin(arg)) * wt  # e^{-i kx ξ} (K, S)
    across = _sinc(0.5 * ky * b)  # cross-section average of e^{-i ky η}
    b3 = b**3 / 12.0
    smith = np.exp(-k * draught)
    out = np.empty((3, k.size), dtype=np.complex128)
    out[0] = (along * (b * across)).sum(axis=1) / np.sum(wt * b)
    out[1] = (along * (-1j * ky * b3 * _moment_shape(0.5 * ky * b))).sum(axis=1) / np.sum(wt * b3)
    out[2] = -(along * (xi * b * across)).sum(axis=1) / np.sum(wt * xi * xi * b)
    return out * smith


@dataclass(frozen=True)
class ShipResponseConfig:
    """The ship's heave, roll and pitch response to waves at its centre of rotation.

    ``model="second_order"``: the box-waterplane Froude-Krylov excitation through one second-order
    system per degree of freedom (see the module docstring); defaults for a frigate-sized ship.
    ``model="table"``: the RAOs of ``rao_file`` (see :func:`load_rao_table`), loaded and checked here.

    Attributes:
        model: ``"second_order"`` or ``"table"``.
        heave_natural_period: s, in [1, 60].
        heave_damping_ratio: in [0.005, 2].
        roll_natural_period: s, in [1, 60].
        roll_damping_ratio: in [0.005, 2].
        pitch_natural_period: s, in [1, 60].
        pitch_damping_ratio: in [0.005, 2].
        length: waterline length L, m, > 0.
        beam: waterline beam B, m, in (0, L].
        mean_draught: mean section draught d (section area over beam), m, in (0, B]: the depth
            of the Smith factor e^{-kd}.
        waterplane_coefficient: Cw in [0.55, 0.95], the fullness of the waterplane
            ``b(ξ) = B (1 - |2ξ/L|^n)``, ``n = Cw/(1 - Cw)``.
        rao_file: CSV file of the ``table`` model ("" otherwise).
        table: the loaded table (``None`` for ``second_order``).
    """

    model: str = "second_order"
    heave_natural_period: float = 5.0
    heave_damping_ratio: float = 0.35
    roll_natural_period: float = 10.0
    roll_damping_ratio: float = 0.08
    pitch_natural_period: float = 5.0
    pitch_damping_ratio: float = 0.40
    length: float = 124.0
    beam: float = 13.7
    mean_draught: float = 3.0
    waterplane_coefficient: float = 0.75
    rao_file: str = ""
    table: RaoTable | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        v.one_of("model", self.model, _MODELS)
        for dof in ("heave", "roll", "pitch"):
            v.in_range(f"{dof}_natural_period", getattr(self, f"{dof}_natural_period"), 1.0, 60.0)
            v.in_range(f"{dof}_damping_ratio", getattr(self, f"{dof}_damping_ratio"), 0.005, 2.0)
        v.positive("length", self.length)
        v.positive("beam", self.beam)
        v.positive("mean_draught", self.mean_draught)
        if self.beam > self.length:
            raise ConfigError(f"beam: expected a value <= length ({self.length}), got {self.beam!r}")
        if self.mean_draught > self.beam:
            raise ConfigError(f"mean_draught: expected a value <= beam ({self.beam}), got {self.mean_draught!r}")
        v.in_range("waterplane_coefficient", self.waterplane_coefficient, 0.55, 0.95)
        if not isinstance(self.rao_file, (str, Path)):
            raise ConfigError(f"rao_file: expected a file name, got {self.rao_file!r}")
        if self.model == "table":
            if not str(self.rao_file):
                raise ConfigError("rao_file: expected a CSV file name with model='table', got ''")
            object.__setattr__(self, "table", load_rao_table(self.rao_file))
        elif str(self.rao_file):
            raise ConfigError(
                f"rao_file: only used with model='table', got {self.rao_file!r} with model={self.model!r}"
            )

    def rao(self, omega: np.ndarray, heading: np.ndarray, ship_speed_mps: float = 0.0) -> np.ndarray:
        """Complex RAOs (3, K) of heave (m/m), roll (rad/m), pitch (rad/m), deck signs.

        Args:
            omega: wave frequencies (K,), rad/s.
            heading: wave headings relative to the ship (K,) or scalar, rad.
            ship_speed_mps: ship speed, m/s (sets the encounter frequency of the second-order model;
                a table is used as given).
        """
        w = np.asarray(omega, dtype=np.float64).reshape(-1)
        beta = np.broadcast_to(np.asarray(heading, dtype=np.float64), w.shape)
        if self.table is not None:
            return self.table(w, beta)
        k = w * w / GRAVITY
        we = w - k * np.cos(beta) * ship_speed_mps
        static = froude_krylov_static(
            k,
            beta,
            length=self.length,
            beam=self.beam,
            draught=self.mean_draught,
            waterplane_coefficient=self.waterplane_coefficient,
        )
        for dof, name in enumerate(("heave", "roll", "pitch")):
            wn = 2.0 * math.pi / getattr(self, f"{name}_natural_period")
            zeta = getattr(self, f"{name}_damping_ratio")
            r = we / wn
            static[dof] /= 1.0 - r * r + 2j * zeta * r
        return static


# --------------------------------------------------------------------------------------------------
# Realisation


@dataclass(frozen=True, eq=False)
class SeaRealisation:
    """One episode's sea: K wave components and the ship's response to each, at the centre of rotation.

    Every signal is ``x(t) = Re(c e^{iωe t})`` summed over the components, ``t`` in s from the
    episode's start.

    Attributes:
        omega: wave frequencies (K,), rad/s.
        heading: wave headings relative to the ship (K,), rad.
        omega_e: encounter frequencies (K,), rad/s (may be <= 0 in following seas).
        amplitude: wave amplitudes (K,), m.
        phase: random phases ε (K,), rad.
        rao: complex RAOs (3, K): heave (m/m), roll (rad/m), pitch (rad/m).
        ship_speed_mps: the ship speed the encounter frequencies were computed for, m/s.
    """

    omega: np.ndarray
    heading: np.ndarray
    omega_e: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    rao: np.ndarray
    ship_speed_mps: float = 0.0

    @property
    def n_components(self) -> int:
        """K."""
        return int(self.omega.size)

    @property
    def wavenumber(self) -> np.ndarray:
        """k = ω²/g (K,), rad/m."""
        return self.omega**2 / GRAVITY

    @property
    def elevation(self) -> np.ndarray:
        """Complex amplitudes (K,) of the wave elevation at the centre of rotation, m."""
        return self.amplitude * np.exp(1j * self.phase)

    @property
    def motion(self) -> np.ndarray:
        """Complex amplitudes (3, K) of heave (m), roll (rad) and pitch (rad) at the centre of rotation."""
        return self.rao * self.elevation

    def variance(self) -> np.ndarray:
        """Time-averaged variances (4,) of heave (m²), roll (rad²), pitch (rad²), elevation (m²): Σ|c|²/2."""
        return np.append(0.5 * np.sum(np.abs(self.motion) ** 2, axis=1), 0.5 * np.sum(self.amplitude**2))

    def kernel_arrays(self, h: float, t0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """The compiled kernels' per-world arrays for sub-step ``h`` (s), starting at time ``t0`` (s).

        Returns:
            ``(phasor, coef)``: phasor (2, K) = (cos, sin) of ``ωe t0 + ε``; coefficients
            (:data:`N_SEA_COEF`, K): heave/roll/pitch amplitudes ``rao·a`` (real rows 0-2,
            imaginary rows 3-5), ωe, cos(ωe h), sin(ωe h), a.
        """
        v.positive("h", h)
        v.finite("t0", t0)
        angle = self.omega_e * t0 + self.phase
        phasor = np.stack([np.cos(angle), np.sin(angle)])
        b = self.rao * self.amplitude
        coef = np.empty((N_SEA_COEF, self.n_components))
        coef[_RE : _RE + 3] = b.real
        coef[_IM : _IM + 3] = b.imag
        coef[COEF_OMEGA] = self.omega_e
        coef[COEF_COS] = np.cos(self.omega_e * h)
        coef[COEF_SIN] = np.sin(self.omega_e * h)
        coef[COEF_ELEVATION] = self.amplitude
        return phasor, coef


def _empty_realisation(ship_speed_mps: float) -> SeaRealisation:
    z = np.zeros(0)
    return SeaRealisation(z, z, z, z, z, np.zeros((3, 0), dtype=np.complex128), ship_speed_mps)


def _band(sea: SeaConfig, n: int = 8193) -> tuple[np.ndarray, np.ndarray]:
    """A frequency grid over the realised band and the spectrum on it (below 0.4 ωp the energy is < 1e-20)."""
    wp = sea.peak_frequency
    grid = np.linspace(0.4 * wp, sea.cutoff_frequency, n)
    return grid, sea.density(grid)


def _spreading_grid(s: float, n: int = 2049) -> tuple[np.ndarray, np.ndarray]:
    """Angles (n,) in [-π/2, π/2] and the normalised cos^{2s} spreading D on them, 1/rad."""
    theta = np.linspace(-0.5 * math.pi, 0.5 * math.pi, n)
    d = np.cos(theta).clip(0.0, None) ** (2.0 * s)
    return theta, d / integrate.trapezoid(d, theta)


def _inverse_cdf(x: np.ndarray, density: np.ndarray, q: np.ndarray) -> np.ndarray:
    cdf = integrate.cumulative_trapezoid(density, x, initial=0.0)
    cdf = cdf / cdf[-1] + np.linspace(0.0, 1e-12, x.size)  # strictly increasing for interp
    return np.interp(q * cdf[-1], cdf, x)


def realise(
    sea: SeaConfig, response: ShipResponseConfig, ship_speed_mps: float, rng: np.random.Generator
) -> SeaRealisation:
    """Draw one episode's sea and the ship's response to it.

    Args:
        sea: the sea (disabled: a realisation with no components, whose motion is zero).
        response: the ship's RAOs.
        ship_speed_mps: ship speed through the water, m/s, >= 0.
        rng: the episode's generator; it draws K energy quantiles, K phases, then a permutation and
            K uniforms for the directions (also when long-crested, so that the frequencies and
            phases of a seed do not depend on the spreading).

    Returns:
        The realisation; :meth:`SeaRealisation.kernel_arrays` gives its compiled state.
    """
    speed = v.non_negative("ship_speed_mps", ship_speed_mps)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    if not sea.enabled:
        return _empty_realisation(speed)
    n = sea.n_components
    grid, density = _band(sea)
    band_m0 = float(integrate.trapezoid(density, grid))
    quantile = (np.arange(n) + rng.random(n)) / n
    phase = rng.uniform(0.0, 2.0 * math.pi, n)
    spread = (rng.permutation(n) + rng.random(n)) / n  # directions stratified too, in random order
    omega = _inverse_cdf(grid, density, quantile)
    heading = np.full(n, sea.wave_heading)
    if sea.spreading_exponent > 0:
        heading = heading + _inverse_cdf(*_spreading_grid(sea.spreading_exponent), spread)
    heading = np.mod(heading, 2.0 * math.pi)
    omega_e = omega - omega * omega / GRAVITY * np.cos(heading) * speed
    amplitude = np.full(n, math.sqrt(2.0 * band_m0 / n))
    rao = response.rao(omega, heading, speed)
    arrays = (omega, heading, omega_e, amplitude, phase, rao)
    for a in arrays:
        a.setflags(write=False)
    return SeaRealisation(*arrays, ship_speed_mps=speed)


# --------------------------------------------------------------------------------------------------
# Moments and direct evaluation


def spectral_moment(sea: SeaConfig, order: int = 0, *, band: bool = False) -> float:
    """``m_n = ∫ ωⁿ S(ω) dω`` of the configured spectrum, m² (rad/s)ⁿ.

    Args:
        sea: the sea.
        order: n >= 0 (m4 of these spectra diverges without ``band``).
        band: integrate over the realised band ``[0, cutoff_ratio ωp]`` only (else over (0, ∞)).
    """
    if isinstance(order, bool) or not isinstance(order, int) or order < 0:
        raise ValueError(f"order: expected an integer >= 0, got {order!r}")
    if order >= 4 and not band:
        raise ValueError(f"order: m{order} of an ω⁻⁵ spectrum diverges; pass band=True")
    wp = sea.peak_frequency
    upper = sea.cutoff_frequency if band else np.inf

    def f(w: float) -> float:
        return float(w**order * sea.density(np.array([w]))[0])

    pieces = [(a * wp, min(b * wp, upper)) for a, b in _QUAD_PIECES if a * wp < upper]
    return float(sum(integrate.quad(f, a, b, limit=200, epsabs=0.0, epsrel=1e-10)[0] for a, b in pieces))


def response_moments(sea: SeaConfig, response: ShipResponseConfig, ship_speed_mps: float, order: int = 0) -> np.ndarray:
    """RAO-weighted spectral moments over the realised band: ``∫∫ ωeⁿ |RAO|² S(ω) D(θ) dθ dω``.

    With ``order=0`` these are the variances a realisation has on average; ``order=2`` gives the
    variances of the rates.

    Returns:
        (4,): heave (m²), roll (rad²), pitch (rad²), wave elevation at the centre (m²), times (rad/s)ⁿ.
    """
    speed = v.non_negative("ship_speed_mps", ship_speed_mps)
    spread = sea.spreading_exponent > 0
    grid, density = _band(sea, 2049 if spread else 16385)
    if spread:
        theta, weight = _spreading_grid(sea.spreading_exponent, 61)
        weight = weight * np.gradient(theta)
        weight[[0, -1]] *= 0.5  # trapezoid rule
    else:
        theta, weight = np.zeros(1), np.ones(1)
    out = np.zeros(4)
    for th, wt in zip(theta, weight, strict=True):
        beta = np.full(grid.size, sea.wave_heading + th)
        rao = response.rao(grid, beta, speed)
        we = grid - grid * grid / GRAVITY * np.cos(beta) * speed
        gain = np.vstack([np.abs(rao) ** 2, np.ones(grid.size)]) * np.abs(we) ** order
        out += wt * integrate.trapezoid(gain * density, grid, axis=1)
    return out


def evaluate(realisation: SeaRealisation, t: np.ndarray | float) -> dict[str, np.ndarray]:
    """Heave, roll, pitch, the wave elevation and their rates at times ``t``, by direct sin/cos.

    Args:
        realisation: the episode's sea.
        t: times, s, any shape.

    Returns:
        ``{"heave", "roll", "pitch", "heave_rate", "roll_rate", "pitch_rate", "elevation",
        "elevation_rate"}``, each of ``t``'s shape (m, rad, m/s, rad/s).
    """
    t_arr = np.asarray(t, dtype=np.float64)
    flat = t_arr.reshape(-1)
    coef = np.vstack([realisation.motion, realisation.elevation])  # (4, K)
    iw = 1j * realisation.omega_e
    values = np.empty((4, flat.size))
    rates = np.empty((4, flat.size))
    chunk = 16384
    for start in range(0, flat.size, chunk):
        e = np.exp(1j * np.outer(flat[start : start + chunk], realisation.omega_e))  # (n, K)
        values[:, start : start + chunk] = (e @ coef.T).real.T
        rates[:, start : start + chunk] = (e @ (coef * iw).T).real.T
    names = ("heave", "roll", "pitch", "elevation")
    out = {name: values[i].reshape(t_arr.shape) for i, name in enumerate(names)}
    out.update({f"{name}_rate": rates[i].reshape(t_arr.shape) for i, name in enumerate(names)})
    return out


def sea_motion_at(phasor: np.ndarray, coef: np.ndarray, offsets_s: np.ndarray) -> np.ndarray:
    """Heave, roll, pitch and their rates of many worlds at times offset from their phasors' time.

    A read-only look at the realisation the simulator holds (``WorldArrays.sea_phasor`` and
    ``sea_coef``): the sea is a sum of components, so its past and future are known exactly.

    Args:
        phasor: (W, 2, K) = (cos, sin) of ``ωe t + ε`` at each world's current time t.
        coef: (W, N_SEA_COEF, K) from :meth:`SeaRealisation.kernel_arrays`.
        offsets_s: (T,) times relative to t, s (negative: the past).

    Returns:
        (W, T, 6): :data:`MOTION_NAMES` at ``t + offsets_s`` (m, rad, m/s, rad/s).
    """
    tau = np.asarray(offsets_s, dtype=np.float64).reshape(-1)
    w = coef[:, COEF_OMEGA, None, :]  # (W, 1, K)
    turn_c, turn_s = np.cos(w * tau[None, :, None]), np.sin(w * tau[None, :, None])  # (W, T, K)
    c = phasor[:, 0, None, :] * turn_c - phasor[:, 1, None, :] * turn_s
    s = phasor[:, 1, None, :] * turn_c + phasor[:, 0, None, :] * turn_s
    re, im = coef[:, _RE : _RE + 3], coef[:, _IM : _IM + 3]  # (W, 3, K)
    out = np.empty((coef.shape[0], tau.size, 6))
    out[..., :3] = np.einsum("wtk,wdk->wtd", c, re) - np.einsum("wtk,wdk->wtd", s, im)
    # d/dt of Re(b e^{iφ}) = Re(iω b e^{iφ}): -ω (re s + im c)
    out[..., 3:] = -np.einsum("wtk,wdk->wtd", w * s, re) - np.einsum("wtk,wdk->wtd", w * c, im)
    return out


# --------------------------------------------------------------------------------------------------
# Compiled kernels

_Motion = tuple[float, float, float, float, float, float]


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _add_component(acc: _Motion, coef: np.ndarray, k: int, c: float, s: float) -> _Motion:  # pragma: no cover
    """``acc`` plus component ``k``'s heave, roll, pitch and their rates, its phasor at ``(c, s)``."""
    w = coef[6, k]
    dc = -w * s  # Re(iω e^{iφ})
    ds = w * c  # Im(iω e^{iφ})
    return (
        acc[0] + (coef[0, k] * c - coef[3, k] * s),
        acc[1] + (coef[1, k] * c - coef[4, k] * s),
        acc[2] + (coef[2, k] * c - coef[5, k] * s),
        acc[3] + (coef[0, k] * dc - coef[3, k] * ds),
        acc[4] + (coef[1, k] * dc - coef[4, k] * ds),
        acc[5] + (coef[2, k] * dc - coef[5, k] * ds),
    )


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _turn(coef: np.ndarray, k: int, c: float, s: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """Component ``k``'s phasor ``(c, s)`` one sub-step later, times ``e^{iωe h}`` (rows 7, 8 of ``coef``)."""
    return c * coef[7, k] - s * coef[8, k], c * coef[8, k] + s * coef[7, k]


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sea_motion(phasor: np.ndarray, coef: np.ndarray) -> _Motion:  # pragma: no cover - compiled
    """Heave (m), roll, pitch (rad) and their rates (m/s, rad/s) at the phasors' time.

    Args:
        phasor: (2, K) = (cos, sin) of ``ωe t + ε``.
        coef: (N_SEA_COEF, K) from :meth:`SeaRealisation.kernel_arrays`.
    """
    acc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(phasor.shape[1]):
        acc = _add_component(acc, coef, k, phasor[0, k], phasor[1, k])
    return acc


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sea_advance(phasor: np.ndarray, coef: np.ndarray) -> None:  # pragma: no cover - compiled
    """Turn every phasor (2, K) in place by one sub-step, ``e^{iωe h}`` (rows 7, 8 of ``coef``)."""
    for k in range(phasor.shape[1]):
        phasor[0, k], phasor[1, k] = _turn(coef, k, phasor[0, k], phasor[1, k])


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sea_motion_advance(phasor: np.ndarray, coef: np.ndarray) -> _Motion:  # pragma: no cover - compiled
    """:func:`sea_motion` at the current time, then :func:`sea_advance`, in one pass over the components.

    Args:
        phasor: (2, K) float64, the world's phasors at time t; left at t + h.
        coef: (N_SEA_COEF, K) float64, the world's coefficients.

    Returns:
        (heave m, roll rad, pitch rad, heave rate m/s, roll rate rad/s, pitch rate rad/s) at t.
    """
    acc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(phasor.shape[1]):
        c = phasor[0, k]
        s = phasor[1, k]
        acc = _add_component(acc, coef, k, c, s)
        phasor[0, k], phasor[1, k] = _turn(coef, k, c, s)
    return acc


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sea_advance_motion(phasor: np.ndarray, coef: np.ndarray) -> _Motion:  # pragma: no cover - compiled
    """:func:`sea_advance`, then :func:`sea_motion` at the new time, in one pass over the components.

    The simulator's form: the phasors hold the deck's current time, and each physics sub-step
    needs the motion at its end.

    Returns:
        (heave m, roll rad, pitch rad, heave rate m/s, roll rate rad/s, pitch rate rad/s) at t + h.
    """
    acc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(phasor.shape[1]):
        c, s = _turn(coef, k, phasor[0, k], phasor[1, k])
        phasor[0, k] = c
        phasor[1, k] = s
        acc = _add_component(acc, coef, k, c, s)
    return acc


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sea_elevation(phasor: np.ndarray, coef: np.ndarray) -> tuple[float, float]:  # pragma: no cover - compiled
    """Wave elevation (m) and its rate (m/s) at the centre of rotation at the phasors' time."""
    z = zd = 0.0
    for k in range(phasor.shape[1]):
        a = coef[9, k]
        z += a * phasor[0, k]
        zd -= a * coef[6, k] * phasor[1, k]
    return z, zd


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _advance_record(phasor: np.ndarray, coef: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    for n in range(out.shape[0]):
        out[n, 6], out[n, 7] = sea_elevation(phasor, coef)
        values = sea_motion_advance(phasor, coef)
        for j in range(6):
            out[n, j] = values[j]


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _motion_advance_worlds(
    phasors: np.ndarray, coefs: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    for w in range(phasors.shape[0]):
        values = sea_motion_advance(phasors[w], coefs[w])
        for j in range(6):
            out[w, j] = values[j]


def _check_arrays(phasor: np.ndarray, coef: np.ndarray, lead: int) -> None:
    for name, a, rows in (("phasor", phasor, 2), ("coef", coef, N_SEA_COEF)):
        if not isinstance(a, np.ndarray) or a.dtype != np.float64 or not a.flags.c_contiguous:
            raise TypeError(f"{name}: expected a C-contiguous float64 array, got {type(a).__name__}")
        if a.ndim != lead + 2 or a.shape[-2] != rows:
            raise ValueError(f"{name}: expected shape ({'W, ' * lead}{rows}, K), got {a.shape}")
    if phasor.shape[-1] != coef.shape[-1] or phasor.shape[:-2] != coef.shape[:-2]:
        raise ValueError(f"phasor {phasor.shape} and coef {coef.shape} do not match")


def advance_record(phasor: np.ndarray, coef: np.ndarray, n_steps: int) -> np.ndarray:
    """Run the compiled step ``n_steps`` times from ``phasor`` (advanced in place), recording each step.

    Args:
        phasor: (2, K) float64, as from :meth:`SeaRealisation.kernel_arrays`.
        coef: (N_SEA_COEF, K) float64.
        n_steps: number of sub-steps.

    Returns:
        (n_steps, 8): the six values of :data:`MOTION_NAMES`, then the elevation and its rate, at
        ``t0 + n h`` for n = 0 .. n_steps - 1.
    """
    _check_arrays(phasor, coef, 0)
    out = np.empty((int(n_steps), 8))
    _advance_record(phasor, coef, out)
    return out


def sea_motion_advance_worlds(phasors: np.ndarray, coefs: np.ndarray) -> np.ndarray:
    """:func:`sea_motion_advance` for every world: phasors (W, 2, K) advanced in place, coefs (W, N_SEA_COEF, K).

    Returns:
        (W, 6): :data:`MOTION_NAMES` per world at the phasors' time before the step.
    """
    _check_arrays(phasors, coefs, 1)
    out = np.empty((phasors.shape[0], 6))
    _motion_advance_worlds(phasors, coefs, out)
    return out
