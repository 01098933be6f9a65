"""The moving, oscillating deck (paper section 5), as a rigid body over a flat sea.

The deck's origin moves as ``p0 + v t`` plus a heave ``h(t)``; the deck tilts by roll
``r(t)`` about its x axis and pitch ``p(t)`` about the y axis, its x axis at a fixed heading
``psi`` from the world x axis (the paper's deck: 0, the world axes). Heave, roll and pitch are
each a sum of sinusoids ``a sin(w t + phase)`` (:func:`deck_kinematics_into`), so a rougher sea
is configuration, not code; an irregular sea drives them through the ship's response instead
(:func:`ship_deck_pose_into`, :mod:`swarm_env.physics.sea`), about the ship's centre of rotation,
so that a pad away from it sees the lever-arm heave of pitch and roll. The deck is the
rectangle ``x_min <= dx <= x_max, y_min <= dy <= y_max`` in deck coordinates; around it is water
at ``z = water_level``.

Rotation from deck to world: ``R = Rz(psi) Ry(pitch) Rx(roll)``; a positive pitch tilts the
deck's x axis (the bow) down, a positive roll tilts its y axis (port) up. With ``psi = 0`` every
formula reduces, bit for bit, to the world-aligned deck of v0.1.

The compiled kernels (:func:`deck_kinematics_into`, :func:`ship_deck_pose_into`,
:func:`deck_point`, :func:`surface_below`) serve the batched simulator; :func:`deck_pose` and
:func:`surface_at` map them over arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from swarm_env import validation as v
from swarm_env.errors import ConfigError

__all__ = [
    "DECK_POSE_NAMES",
    "N_POSE",
    "DeckConfig",
    "Sinusoid",
    "deck_kinematics_into",
    "deck_point",
    "deck_points",
    "deck_pose",
    "heading_trig",
    "set_heading",
    "ship_deck_pose_into",
    "sinusoid_motion",
    "surface_at",
    "surface_below",
]

#: Order of the values in a deck pose vector (see :func:`deck_pose`); the last six cache
#: the trigonometry of roll, pitch and heading for the compiled callers.
DECK_POSE_NAMES = (
    "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "roll_rate", "pitch_rate",
    "cos_roll", "sin_roll", "cos_pitch", "sin_pitch", "cos_heading", "sin_heading",
)  # fmt: skip
N_POSE = len(DECK_POSE_NAMES)
HEAVE, ROLL, PITCH = 0, 1, 2


@dataclass(frozen=True)
class Sinusoid:
    """One term ``amplitude * sin(frequency * t + phase)``.

    Attributes:
        amplitude: m for heave, rad for roll and pitch; >= 0.
        frequency: angular frequency, rad/s; >= 0.
        phase: rad; replaced by a draw in [0, 2 pi) when the deck's phases are randomised.
    """

    amplitude: float
    frequency: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        v.non_negative("amplitude", self.amplitude)
        v.non_negative("frequency", self.frequency)
        v.finite("phase", self.phase)


@dataclass(frozen=True)
class DeckConfig:
    """A rigid deck: translation, heave/roll/pitch oscillations and a finite rectangle.

    Attributes:
        initial_position: deck origin at t = 0, (x, y, z) in m.
        velocity: constant translation velocity, (vx, vy, vz) in m/s.
        heave: heave terms (m).
        roll: roll terms (rad).
        pitch: pitch terms (rad).
        extent: ``(x_min, x_max, y_min, y_max)`` of the deck rectangle in deck coordinates, m.
        heading_deg: the deck x axis' heading from the world x axis, deg (the paper's deck: 0;
            a ship's course sets it per episode, see :mod:`swarm_env.physics.ship`).
        water_level: sea level, m.
        randomise_phases: draw every term's phase uniformly from the episode's seed.
        amplitude_scale_range: each episode scales all amplitudes by a factor drawn uniformly
            from this range (``(1, 1)``: no scaling).
    """

    initial_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity: tuple[float, float, float] = (0.5, 0.5, 0.0)
    heave: tuple[Sinusoid, ...] = (Sinusoid(1.0, 0.1),)
    roll: tuple[Sinusoid, ...] = ()
    pitch: tuple[Sinusoid, ...] = ()
    extent: tuple[float, float, float, float] = (-45.0, 55.0, -18.0, 22.0)
    heading_deg: float = 0.0
    water_level: float = 0.0
    randomise_phases: bool = False
    amplitude_scale_range: tuple[float, float] = (1.0, 1.0)
    n_terms: int = field(init=False)

    def __post_init__(self) -> None:
        v.float_array("initial_position", self.initial_position, (3,))
        v.float_array("velocity", self.velocity, (3,))
        ext = v.float_array("extent", self.extent, (4,))
        if not (ext[0] < ext[1] and ext[2] < ext[3]):
            raise ConfigError(f"extent: expected x_min < x_max and y_min < y_max, got {tuple(self.extent)}")
        v.finite("water_level", self.water_level)
        v.finite("heading_deg", self.heading_deg)
        for name in ("heave", "roll", "pitch"):
            terms = getattr(self, name)
            if not all(isinstance(t, Sinusoid) for t in terms):
                raise ConfigError(f"{name}: expected a tuple of Sinusoid, got {terms!r}")
        for name in ("roll", "pitch"):
            total = sum(t.amplitude for t in getattr(self, name))
            if total >= math.radians(45):
                raise ConfigError(f"{name}: expected total amplitude < 45 deg, got {math.degrees(total):.1f} deg")
        lo, hi = v.float_array("amplitude_scale_range", self.amplitude_scale_range, (2,))
        if not 0 <= lo <= hi:
            raise ConfigError(f"amplitude_scale_range: expected 0 <= low <= high, got {self.amplitude_scale_range}")
        object.__setattr__(self, "n_terms", max(1, len(self.heave), len(self.roll), len(self.pitch)))

    def contains(self, deck_xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether deck-frame points (..., 2) lie at least ``margin`` m inside the rectangle."""
        x_min, x_max, y_min, y_max = self.extent
        p = np.asarray(deck_xy, dtype=np.float64)
        return (
            (p[..., 0] >= x_min + margin)
            & (p[..., 0] <= x_max - margin)
            & (p[..., 1] >= y_min + margin)
            & (p[..., 1] <= y_max - margin)
        )

    def waves(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """The oscillation terms as an array (3, n_terms, 3): [heave|roll|pitch][term][a, w, phase].

        With ``rng`` and randomised phases (or an amplitude scale range), the episode's draws
        are applied: phases uniform in [0, 2 pi), amplitudes times one uniform factor.
        """
        out = np.zeros((3, self.n_terms, 3))
        for dof, terms in enumerate((self.heave, self.roll, self.pitch)):
            for k, term in enumerate(terms):
                out[dof, k] = (term.amplitude, term.frequency, term.phase)
        if rng is not None:
            lo, hi = self.amplitude_scale_range
            if hi > lo:
                out[:, :, 0] *= rng.uniform(lo, hi)
            if self.randomise_phases:
                out[:, :, 2] = rng.uniform(0.0, 2.0 * np.pi, size=(3, self.n_terms))
        return out


@nb.njit(cache=True, nogil=True, error_model="numpy")
def deck_kinematics_into(
    t: float, p0: np.ndarray, vel: np.ndarray, waves: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """Write the deck pose at time ``t`` into ``out`` (16,), ordered as :data:`DECK_POSE_NAMES`.

    The heading entries (``out[14:16]``) are the episode's, set once (:func:`set_heading`) and
    left as they are.

    Args:
        t: time, s.
        p0: initial origin (3,), m.
        vel: translation velocity (3,), m/s.
        waves: oscillation terms (3, K, 3) as from :meth:`DeckConfig.waves`.
        out: pose vector (16,), overwritten but for the heading.
    """
    val0 = 0.0
    rate0 = 0.0
    val1 = 0.0
    rate1 = 0.0
    val2 = 0.0
    rate2 = 0.0
    for k in range(waves.shape[1]):
        a, w, ph = waves[0, k, 0], waves[0, k, 1], waves[0, k, 2]
        val0 += a * math.sin(w * t + ph)
        rate0 += a * w * math.cos(w * t + ph)
        a, w, ph = waves[1, k, 0], waves[1, k, 1], waves[1, k, 2]
        val1 += a * math.sin(w * t + ph)
        rate1 += a * w * math.cos(w * t + ph)
        a, w, ph = waves[2, k, 0], waves[2, k, 1], waves[2, k, 2]
        val2 += a * math.sin(w * t + ph)
        rate2 += a * w * math.cos(w * t + ph)
    out[0] = p0[0] + vel[0] * t
    out[1] = p0[1] + vel[1] * t
    out[2] = p0[2] + vel[2] * t + val0
    out[3] = vel[0]
    out[4] = vel[1]
    out[5] = vel[2] + rate0
    out[6] = val1
    out[7] = val2
    out[8] = rate1
    out[9] = rate2
    out[10] = math.cos(val1)
    out[11] = math.sin(val1)
    out[12] = math.cos(val2)
    out[13] = math.sin(val2)


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def set_heading(out: np.ndarray, cos_heading: float, sin_heading: float) -> None:  # pragma: no cover - compiled
    """Set the heading entries of a deck pose (16,)."""
    out[14] = cos_heading
    out[15] = sin_heading


@nb.njit(cache=True, nogil=True, error_model="numpy")
def ship_deck_pose_into(
    t: float, cor0: np.ndarray, vel: np.ndarray, cor_deck: np.ndarray, motion: tuple, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """The deck pose at time ``t`` of a ship heaving, rolling and pitching about its centre of rotation.

    The centre of rotation C translates as ``cor0 + vel t`` plus the heave; the deck rotates
    about C by ``R = Rz(psi) Ry(pitch) Rx(roll)`` (the heading ``psi`` already in ``out[14:16]``).
    The deck origin O, at deck coordinates ``-cor_deck`` from C, is then
    ``C + R (-cor_deck)`` and moves at ``v_C + omega x R (-cor_deck)``: a pad away from the
    centre of rotation sees the lever-arm heave of pitch and roll.

    Args:
        t: time, s.
        cor0: world position of C at t = 0 with the ship at rest, (3,), m.
        vel: ship velocity, (3,), m/s.
        cor_deck: C in deck coordinates (x, y, z), (3,), m.
        motion: ``(heave, roll, pitch, heave_rate, roll_rate, pitch_rate)`` at C, m, rad, m/s,
            rad/s (:func:`swarm_env.physics.sea.sea_motion_advance`).
        out: the pose (16,), overwritten but for the heading.
    """
    heave, roll, pitch, heave_rate, roll_rate, pitch_rate = motion
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    ch, sh = out[14], out[15]
    # R (-c), c the centre of rotation in deck coordinates
    cx, cy, cz = -cor_deck[0], -cor_deck[1], -cor_deck[2]
    bx = cp * cx + sp * sr * cy + sp * cr * cz
    by = cr * cy - sr * cz
    lx, ly, lz = ch * bx - sh * by, sh * bx + ch * by, -sp * cx + cp * sr * cy + cp * cr * cz
    ax, ay = roll_rate * cp, pitch_rate
    wx, wy, wz = ch * ax - sh * ay, sh * ax + ch * ay, -roll_rate * sp
    out[0] = cor0[0] + vel[0] * t + lx
    out[1] = cor0[1] + vel[1] * t + ly
    out[2] = cor0[2] + vel[2] * t + heave + lz
    out[3] = vel[0] + wy * lz - wz * ly
    out[4] = vel[1] + wz * lx - wx * lz
    out[5] = vel[2] + heave_rate + wx * ly - wy * lx
    out[6] = roll
    out[7] = pitch
    out[8] = roll_rate
    out[9] = pitch_rate
    out[10] = cr
    out[11] = sr
    out[12] = cp
    out[13] = sp


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def deck_point(pose: np.ndarray, dx: float, dy: float) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """World position (x, y, z) of the deck point with deck coordinates (dx, dy), m.

    Args:
        pose: deck pose (16,) from :func:`deck_kinematics_into`.
        dx: deck x coordinate, m.
        dy: deck y coordinate, m.
    """
    cr, sr, cp, sp, ch, sh = pose[10], pose[11], pose[12], pose[13], pose[14], pose[15]
    # Rz(psi) (cp dx + sp sr dy, cr dy), summed in this order so that at heading 0 (ch = 1,
    # sh = 0) every rounding is v0.1's world-aligned deck's
    return (
        pose[0] + ch * cp * dx + ch * sp * sr * dy - sh * cr * dy,
        pose[1] + ch * cr * dy + sh * cp * dx + sh * sp * sr * dy,
        pose[2] - sp * dx + cp * sr * dy,
    )


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def surface_below(
    pose: np.ndarray, x: float, y: float
) -> tuple[float, float, float, float, float, float, float, float, float]:  # pragma: no cover - compiled
    """The deck surface point vertically above or below world ``(x, y)``.

    Args:
        pose: deck pose (16,) from :func:`deck_kinematics_into`.
        x: world x, m.
        y: world y, m.

    Returns:
        Nine values: surface height z_s (m), deck coordinates dx, dy (m), surface velocity
        (vx, vy, vz) at that point (m/s), and the deck's unit normal (nx, ny, nz).
    """
    cr, sr, cp, sp, ch, sh = pose[10], pose[11], pose[12], pose[13], pose[14], pose[15]
    rx = x - pose[0]
    ry = y - pose[1]
    ux, uy = ch * rx + sh * ry, ch * ry - sh * rx  # the offset in the heading frame
    dy = uy / cr
    dx = (ux - sp * sr * dy) / cp
    rz = -sp * dx + cp * sr * dy
    # angular velocity of the deck: Rz(psi) (pitch_rate e_y + roll_rate Ry(pitch) e_x)
    ax, ay = pose[8] * cp, pose[9]
    wx = ch * ax - sh * ay
    wy = sh * ax + ch * ay
    wz = -pose[8] * sp
    nx, ny = sp * cr, -sr
    return (
        pose[2] + rz,
        dx,
        dy,
        pose[3] + wy * rz - wz * ry,
        pose[4] + wz * rx - wx * rz,
        pose[5] + wx * ry - wy * rx,
        ch * nx - sh * ny,
        sh * nx + ch * ny,
        cp * cr,
    )


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _deck_pose_rows(
    t: np.ndarray, p0: np.ndarray, vel: np.ndarray, waves: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    for r in range(t.shape[0]):
        deck_kinematics_into(t[r], p0, vel, waves, out[r])


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _deck_point_rows(poses: np.ndarray, dxy: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    for r in range(dxy.shape[0]):
        out[r, 0], out[r, 1], out[r, 2] = deck_point(poses[r], dxy[r, 0], dxy[r, 1])


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _surface_rows(poses: np.ndarray, xy: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    for r in range(xy.shape[0]):
        values = surface_below(poses[r], xy[r, 0], xy[r, 1])
        for k in range(9):
            out[r, k] = values[k]


def deck_pose(
    config: DeckConfig, t: np.ndarray | float, *, waves: np.ndarray | None = None, heading_deg: float = 0.0
) -> np.ndarray:
    """The deck pose at times ``t``.

    Args:
        config: the deck.
        t: times, s, any shape.
        waves: the episode's oscillation terms (3, K, 3); default ``config.waves()``.
        heading_deg: the deck x axis' heading from the world x axis, deg.

    Returns:
        Array (*t.shape, 16) ordered as :data:`DECK_POSE_NAMES`.
    """
    t_arr = np.asarray(t, dtype=np.float64)
    w = config.waves() if waves is None else np.ascontiguousarray(waves, dtype=np.float64)
    out = np.empty((t_arr.size, N_POSE))
    out[:, 14], out[:, 15] = heading_trig(heading_deg)
    _deck_pose_rows(
        t_arr.reshape(-1),
        np.asarray(config.initial_position, dtype=np.float64),
        np.asarray(config.velocity, dtype=np.float64),
        w,
        out,
    )
    return out.reshape(*t_arr.shape, N_POSE)


def sinusoid_motion(waves: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Heave, roll, pitch and their rates of many worlds' sinusoidal decks at given times.

    The numpy form of :func:`deck_kinematics_into`'s oscillation (no translation), for looking
    at a deck's past or future without stepping it.

    Args:
        waves: (W, 3, K, 3) each world's terms, as from :meth:`DeckConfig.waves`.
        t: (W, T) times, s.

    Returns:
        (W, T, 6): heave (m), roll, pitch (rad), heave rate (m/s), roll rate, pitch rate (rad/s).
    """
    a, w, ph = waves[..., 0], waves[..., 1], waves[..., 2]  # (W, 3, K)
    arg = w[:, None] * np.asarray(t, dtype=np.float64)[:, :, None, None] + ph[:, None]  # (W, T, 3, K)
    out = np.empty((*arg.shape[:2], 6))
    out[..., :3] = np.sum(a[:, None] * np.sin(arg), axis=-1)
    out[..., 3:] = np.sum((a * w)[:, None] * np.cos(arg), axis=-1)
    return out


def heading_trig(heading_deg: float) -> tuple[float, float]:
    """``(cos, sin)`` of a heading in degrees; exactly ``(1.0, 0.0)`` for 0, so that the
    world-aligned deck stays bit-identical."""
    if heading_deg == 0.0:
        return 1.0, 0.0
    psi = math.radians(heading_deg)
    return math.cos(psi), math.sin(psi)


def _broadcast_rows(pose: np.ndarray, xy: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    pose = np.asarray(pose, dtype=np.float64)
    xy = np.asarray(xy, dtype=np.float64)
    if pose.shape[-1:] != (N_POSE,):
        raise ValueError(f"pose: expected shape (..., {N_POSE}), got {pose.shape}")
    if xy.shape[-1:] != (2,):
        raise ValueError(f"{name}: expected shape (..., 2), got {xy.shape}")
    lead = np.broadcast_shapes(pose.shape[:-1], xy.shape[:-1])
    p = np.ascontiguousarray(np.broadcast_to(pose, (*lead, N_POSE))).reshape(-1, N_POSE)
    q = np.ascontiguousarray(np.broadcast_to(xy, (*lead, 2))).reshape(-1, 2)
    return p, q, lead


def deck_points(pose: np.ndarray, deck_xy: np.ndarray) -> np.ndarray:
    """World positions of deck-surface points given in deck coordinates (:func:`deck_point`, mapped).

    Args:
        pose: deck poses (..., 16), broadcastable against ``deck_xy``'s leading shape.
        deck_xy: deck coordinates (..., 2), m.

    Returns:
        World positions (..., 3), m.
    """
    p, q, lead = _broadcast_rows(pose, deck_xy, "deck_xy")
    out = np.empty((q.shape[0], 3))
    _deck_point_rows(p, q, out)
    return out.reshape(*lead, 3)


def surface_at(pose: np.ndarray, xy: np.ndarray) -> dict[str, np.ndarray]:
    """The deck surface below world points.

    Args:
        pose: deck poses (..., 16), broadcastable against ``xy``'s leading shape.
        xy: world points (..., 2), m.

    Returns:
        ``{"height": (...), "deck_xy": (..., 2), "velocity": (..., 3), "normal": (..., 3)}``:
        surface height (m), deck coordinates of the point (m), the surface velocity there
        (m/s) and the deck's unit normal.
    """
    p, q, lead = _broadcast_rows(pose, xy, "xy")
    out = np.empty((q.shape[0], 9))
    _surface_rows(p, q, out)
    out = out.reshape(*lead, 9)
    return {
        "height": out[..., 0],
        "deck_xy": out[..., 1:3],
        "velocity": out[..., 3:6],
        "normal": out[..., 6:9],
    }
