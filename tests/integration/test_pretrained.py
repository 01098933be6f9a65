"""Each shipped policy loads and, on a handful of its held-out seeds, performs as published."""

from __future__ import annotations

import json

import pytest

from baselines.evaluate import evaluate
from training.pretrained import pretrained_names, pretrained_root, resolve_policy
from training.publish import scenario_of_results

NAMES = pretrained_names()
N_EPISODES = 5


def test_the_promised_policies_are_shipped():
    assert {"paper", "rough_sea"} <= set(NAMES)


def _published_cases() -> list[tuple[str, str, dict]]:
    """(name, scenario spec, the policy's published entry) for every shipped policy and scenario."""
    cases = []
    for name in NAMES:
        published = json.loads((pretrained_root() / name / "results.json").read_text())
        for entry in published["entries"]:
            if entry["policy"] == f"pretrained:{name}":
                cases.append((name, entry.get("scenario_spec", published["scenario"]), entry))
    return cases


CASES = _published_cases()


def test_every_shipped_policy_has_a_published_evaluation():
    assert {name for name, _, _ in CASES} == set(NAMES)


@pytest.mark.parametrize(("name", "spec", "ours"), CASES, ids=[f"{n}-{e['scenario']}" for n, _, e in CASES])
def test_shipped_policy_lands_as_published(name, spec, ours):
    policy = resolve_policy(f"pretrained:{name}")
    # the first seeds of the published held-out set
    got = evaluate(policy, scenario_of_results(spec), N_EPISODES, ours["seed"]).summary
    assert got["scenario"] == ours["scenario"]
    # a handful of seeds cannot match 100 exactly; these tolerances catch a broken policy,
    # a changed observation, action or reward definition, or a changed simulator
    assert got["safe_touchdown_rate"] >= ours["safe_touchdown_rate"] - 0.1
    assert got["landed_rate"] >= ours["landed_rate"] - 0.2
    if got["landing_error_m"]["mean"] is None:
        # none of the few seeds landed a drone (sea_state_6 out of the 0.8 kg quad's envelope: the swarm
        # holds): the published set must land almost none either
        assert ours["landed_rate"] <= 0.05
    elif ours["landing_error_m"]["mean"] is not None:
        assert got["landing_error_m"]["mean"] <= ours["landing_error_m"]["mean"] * 1.5 + 0.1
        assert got["impact_energy_j"]["mean"] <= ours["impact_energy_j"]["mean"] * 2.0 + 1e-3
