"""The physical touchdown in the simulator: first contact, land detector, outcomes decided by the dynamics.

Drones dropped onto a still deck (``paper``'s formation, deck held still and level, rotors and
drag off, zero thrust by a direct input) meet it at sqrt(2 g h) and are judged ``SAFE``, ``HARD``
or ``GEAR_FAIL`` by that speed; on a tilted deck beyond friction they slide, unless the deck lock
holds them; ``paper`` and ``rough_sea`` keep the instant model, the real-sea presets the physical one.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from swarm_env.physics.contact import SecuringConfig, TouchdownConfig
from swarm_env.physics.deck import Sinusoid, deck_points
from swarm_env.swarm.outcomes import (
    OUTCOME_NAMES,
    TOUCHDOWN_FIELDS,
    Failure,
    SafetyThresholds,
    Status,
    Touchdown,
    Verdict,
)
from swarm_env.swarm.scenario import ScenarioConfig, make_scenario
from swarm_env.swarm.simulator import SwarmSimulator

G = 9.81
#: Foot normal speeds at first contact, m/s: either side of the safe (1.0) and gear-fail (2.45) limits.
SPEEDS = np.array([0.3, 0.6, 0.95, 1.05, 1.5, 2.0, 2.4, 2.5, 2.8, 3.2])
EXPECTED = ["safe", "safe", "safe", "hard", "hard", "hard", "hard", "gear_fail", "gear_fail", "gear_fail"]


def still_deck_scenario(touchdown: TouchdownConfig, roll: float = 0.0) -> ScenarioConfig:
    base = make_scenario("paper")
    rolled = (Sinusoid(roll, 0.0, math.pi / 2),) if roll else ()  # sin(pi / 2) = 1: a constant roll
    deck = dataclasses.replace(base.deck, velocity=(0.0, 0.0, 0.0), heave=(), roll=rolled)
    return base.replace(deck=deck, touchdown=touchdown, max_time=12.0)


def dropped(sim: SwarmSimulator, foot_heights: np.ndarray, roll: float = 0.0) -> None:
    """Every drone still over its slot, its body up along the normal of a deck rolled by ``roll``, its
    feet ``foot_heights`` above the deck."""
    gear = sim.scenario.touchdown.gear
    pads = deck_points(sim.deck[0], sim.slots)
    normal = np.array([0.0, -math.sin(roll), math.cos(roll)])
    sim.state[0] = 0.0
    sim.state[0, :, 7] = -roll
    sim.state[0, :, 9:12] = pads + (gear.height_m + np.asarray(foot_heights))[:, None] * normal


def run_free_fall(sim: SwarmSimulator) -> None:
    zero = np.zeros((1, sim.n_drones, 4))
    for _ in range(sim.scenario.max_steps):
        if sim.done[0]:
            break
        sim.step(zero, direct=True)  # no thrust until the land detector takes over


def test_drops_meet_the_deck_at_sqrt_2gh_and_are_judged_by_that_speed() -> None:
    sim = SwarmSimulator(still_deck_scenario(TouchdownConfig(model="physical")), 1, seed=0)
    dropped(sim, SPEEDS**2 / (2 * G))
    run_free_fall(sim)
    rec = sim.records()
    names = rec.outcome_names()[0].tolist()
    assert names == EXPECTED
    speed = sim.touchdown[0, :, Touchdown.NORMAL_SPEED]
    # the first foot's speed into the deck at the end of the contact sub-step where it touched
    assert np.allclose(speed, SPEEDS, atol=0.03)
    landed = rec.status[0] == Status.LANDED
    assert np.all(sim.failure[0][~landed] == Failure.GEAR_FAIL)
    verdict = sim.touchdown[0, landed, Touchdown.VERDICT]
    assert set(verdict.tolist()) == {float(Verdict.SAFE), float(Verdict.HARD)}
    # settled on four feet, no slide, upright: the dwell's record
    assert np.all(sim.touchdown[0, landed, Touchdown.FEET] == 4)
    assert np.all(sim.touchdown[0, landed, Touchdown.SLIDE] < 0.01)
    assert np.all(sim.touchdown[0, landed, Touchdown.TIP_INDEX] < 0.2)
    # harder contacts, harder shocks
    accel = sim.touchdown[0, landed, Touchdown.PEAK_ACCEL]
    assert np.all(np.diff(accel) > 0)
    # one rule everywhere: the safe rate counts SAFE verdicts (the 20 deg tilt rule is not used)
    safe = SafetyThresholds().safe(sim.touchdown, sim.status)[0]
    assert safe.tolist() == [n == "safe" for n in EXPECTED]
    outcomes = sim.outcomes(0)
    assert [o.outcome for o in outcomes] == EXPECTED
    assert outcomes[0].peak_accel_g is not None and outcomes[0].feet_on_deck == 4.0
    assert set(names) <= set(OUTCOME_NAMES)


def test_after_the_dwell_a_judged_drone_stays_at_rest_on_its_gear() -> None:
    sim = SwarmSimulator(still_deck_scenario(TouchdownConfig(model="physical", dwell_s=2.0)), 1, seed=0)
    dropped(sim, np.full(sim.n_drones, 0.02))
    run_free_fall(sim)
    assert np.all(sim.status[0] == Status.LANDED)
    # the verdict came 2 s after first contact
    t_contact = sim.touchdown[0, :, Touchdown.TIME]
    assert sim.time[0] == pytest.approx(t_contact.max() + 2.0, abs=0.02)
    gear = sim.scenario.touchdown.gear
    settled = gear.height_m - sim.scenario.quad.mass * G / (4 * gear.stiffness_n_per_m)
    before = sim.state[0].copy()
    for _ in range(300):  # 3 s more: still physical, on its feet, at rest (a still deck)
        sim.step(np.zeros((1, sim.n_drones, 4)), direct=True)
    assert np.all(sim.status[0] == Status.LANDED)
    pads = deck_points(sim.deck[0], sim.slots)
    assert np.allclose(sim.state[0, :, 11] - pads[:, 2], settled, atol=1e-3)
    assert np.abs(sim.state[0, :, 9:12] - before[:, 9:12]).max() < 1e-4
    assert np.all(sim.world.gear[0][:, 2::3] == 1.0)  # every foot stuck


def rolling_deck_scenario(roll_amplitude: float) -> ScenarioConfig:
    """A still deck that rolls up from level as ``roll_amplitude sin(0.2 t)`` (rad), 1 m of deck beside
    the slots downhill (deck y from 1 m; the slots are at y = 2 m), a 1 s dwell."""
    base = still_deck_scenario(TouchdownConfig(model="physical", dwell_s=1.0))
    x0, x1, _y0, y1 = base.deck.extent
    deck = dataclasses.replace(base.deck, roll=(Sinusoid(roll_amplitude, 0.2, 0.0),), extent=(x0, x1, 1.0, y1))
    return base.replace(deck=deck, slot_margin=1.0, max_time=8.0)


def judged_then_rolled(roll_amplitude: float) -> tuple[SwarmSimulator, list[np.ndarray], list[float]]:
    """Drop the swarm 1 cm onto the deck, then run to 7 s: the statuses and the deck roll at each step."""
    sim = SwarmSimulator(rolling_deck_scenario(roll_amplitude), 1, seed=0)
    dropped(sim, np.full(sim.n_drones, 0.01))
    statuses, rolls = [], []
    zero = np.zeros((1, sim.n_drones, 4))
    for _ in range(700):
        sim.step(zero, direct=True)
        statuses.append(sim.status[0].copy())
        rolls.append(float(sim.deck[0, 6]))
    return sim, statuses, rolls


def test_a_judged_drone_stays_physical_and_slides_off_when_the_deck_later_rolls_beyond_friction() -> None:
    # the roll passes atan(mu_s 0.6) = 31 deg at t = 4.0 s, long after the verdicts (about 1.1 s)
    sim, statuses, rolls = judged_then_rolled(0.75)
    at = {round(0.01 * (k + 1), 2): s for k, s in enumerate(statuses)}
    # judged SAFE on a deck still rolled under 10 deg, then at rest in settled contact ...
    assert np.all(at[1.3] == Status.LANDED)
    assert np.all(sim.touchdown[0, :, Touchdown.VERDICT] == Verdict.SAFE)
    # ... held by friction until the roll passes mu_s ...
    slide_from = next(k for k, r in enumerate(rolls) if math.tan(r) > 0.6)
    assert np.all(statuses[slide_from - 1] == Status.LANDED)
    # ... then down the deck and off its edge: a loss, recorded when it happens, the verdict kept
    assert np.all(sim.status[0] == Status.FAILED)
    assert np.all(sim.failure[0] == Failure.SLID_OFF)
    assert np.all(sim.records().outcome_names()[0] == "slid_off")
    assert np.all(sim.touchdown[0, :, Touchdown.VERDICT] == Verdict.SAFE)
    assert not SafetyThresholds().safe(sim.touchdown, sim.status).any()
    lost = [next(k for k, s in enumerate(statuses) if s[i] == Status.FAILED) for i in range(sim.n_drones)]
    assert min(lost) > slide_from  # after the roll passed friction, not at the verdict


def test_a_judged_drone_holds_on_a_deck_that_rolls_up_to_just_below_friction() -> None:
    # the roll peaks at 0.5 rad: tan 0.546 < mu_s 0.6, a friction use of 0.91 (full contact sub-steps)
    sim, _statuses, rolls = judged_then_rolled(0.5)
    assert max(rolls) == pytest.approx(0.5, abs=0.01)
    assert np.all(sim.status[0] == Status.LANDED)
    assert np.all(sim.touchdown[0, :, Touchdown.VERDICT] == Verdict.SAFE)
    # its deck y: the deck rolls about its x axis through the origin; only the feet's elastic give
    dy = sim.state[0, :, 10] * math.cos(rolls[-1]) + sim.state[0, :, 11] * math.sin(rolls[-1])
    assert np.all(np.abs(dy - 2.0) < 0.01)


def test_a_drone_hitting_a_landed_one_is_a_collision_for_both_under_the_physical_model() -> None:
    from swarm_env.swarm.step_parts import collisions

    def collide(landed_collide: bool) -> tuple[list[int], list[int]]:
        sw = np.zeros((3, 12))
        sw[:, 9] = [0.0, 0.5, 10.0]  # drone 1 hits drone 0; drone 2 far away
        st = np.array([Status.LANDED, Status.FLYING, Status.LANDED], dtype=np.int8)
        fl = np.zeros(3, dtype=np.int8)
        collisions(sw, st, fl, 1.0, landed_collide)
        return st.tolist(), fl.tolist()

    # physical: the landed drone stays on its gear, so it is lost too
    assert collide(True) == ([Status.FAILED, Status.FAILED, Status.LANDED], [Failure.COLLISION, Failure.COLLISION, 0])
    # instant (v0.1): the flying drone fails alone
    assert collide(False) == ([Status.LANDED, Status.FAILED, Status.LANDED], [0, Failure.COLLISION, 0])


def test_on_a_deck_tilted_beyond_friction_drones_slide_unless_the_lock_holds_them() -> None:
    def landing(lock: bool) -> tuple[np.ndarray, np.ndarray]:
        touchdown = TouchdownConfig(model="physical", securing=SecuringConfig(enabled=lock, force_n=40.0))
        sim = SwarmSimulator(still_deck_scenario(touchdown, roll=math.atan(0.8)), 1, seed=0)
        dropped(sim, np.full(sim.n_drones, 0.01), roll=math.atan(0.8))
        run_free_fall(sim)
        return sim.records().outcome_names()[0], sim.touchdown[0, :, Touchdown.SLIDE]

    free_names, free_slide = landing(False)
    held_names, held_slide = landing(True)
    # without the lock every drone slides down the 38.7 deg deck (tan 0.8 > mu_s 0.6) until the dwell
    # ends or it leaves the deck; with it the drones slide only until the detector confirms (0.35 s)
    assert not np.any(free_names == "safe")
    assert np.all(np.isin(free_names, ["slid_off", "unsettled"]))
    assert np.all(free_slide > 1.0)
    assert np.all(held_names != "slid_off")
    assert np.all(held_slide < 0.3)
    assert np.all(held_slide < 0.2 * free_slide)


def test_presets_select_their_touchdown_model_and_a_scenario_file_either(tmp_path: Path) -> None:
    assert make_scenario("paper").touchdown.model == "instant"
    assert make_scenario("rough_sea").touchdown.model == "instant"
    assert make_scenario("sea_state_4").touchdown.model == "physical"
    assert make_scenario("sea_state_6").touchdown.model == "physical"
    f = tmp_path / "ss4_instant.toml"
    f.write_text('base = "sea_state_4"\n\n[touchdown]\nmodel = "instant"\n')
    assert make_scenario(str(f)).touchdown.model == "instant"
    g = tmp_path / "paper_physical.toml"
    g.write_text(
        'base = "paper"\n\n[touchdown]\nmodel = "physical"\ndwell_s = 3.0\n\n'
        '[touchdown.friction]\npreset = "wet_steel"\n'
    )
    sc = make_scenario(str(g))
    assert sc.touchdown.physical and sc.touchdown.dwell_s == 3.0 and sc.touchdown.friction.static == 0.35


def test_the_instant_model_writes_only_v01s_record() -> None:
    sim = SwarmSimulator("paper", 1, seed=0)
    sim.run()
    td = sim.touchdown[0]
    landed = sim.status[0] == Status.LANDED
    assert landed.any()
    assert np.all(np.isfinite(td[landed, :8]))
    assert np.all(np.isnan(td[:, 8:]))
    outcomes = sim.outcomes(0)
    assert {o.outcome for o in outcomes} <= {"safe", "unsafe", "collision", "water", "timeout"}
    assert all(o.peak_accel_g is None for o in outcomes)
    assert set(TOUCHDOWN_FIELDS) <= set(outcomes[0].as_dict())
