"""Issue 5's accuracy gate: every committed fixture against fixtures/targets.yaml, through the same
evaluate() as `mufric-ecu eval --fixtures`. The misses of today are listed, with why, in
fixtures/known_misses.yaml: a miss not listed is a regression, a listed target that is met must be
deleted from the list (so the list is the truth about the estimator, and targets.yaml is never loosened)."""

import pytest

from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.offline.evaluate import check_targets, compare_known, evaluate, load_known_misses, load_targets
from mufric_ecu.resources import data_dir
from mufric_ecu.sim.fixtures import ALL_FIXTURES, fixture_trace


@pytest.fixture(scope="module")
def results():
    v = load_vehicle()
    p = load_profile("native", v)
    targets = load_targets(data_dir("fixtures") / "targets.yaml")
    return {n: check_targets(evaluate(fixture_trace(n), p, v), targets) for n in ALL_FIXTURES}


def test_every_fixture_meets_its_targets_but_the_listed_misses(results):
    known = load_known_misses(data_dir("fixtures") / "known_misses.yaml")
    assert set(known) <= set(ALL_FIXTURES), "known_misses.yaml names a fixture that does not exist"
    new, fixed = [], []
    for name, res in results.items():
        assert res, f"{name}: no targets checked"
        names = {r["name"] for r in res}
        listed = known.get(name, {})
        assert set(listed) <= names, f"{name}: known_misses.yaml lists targets that do not exist: {set(listed) - names}"
        value = {r["name"]: (r["value"], r["target"]) for r in res}
        n, f = compare_known(res, listed)
        new += [f"{name}: {m} = {value[m][0]} (target {value[m][1]})" for m in n]
        fixed += [f"{name}: {m} = {value[m][0]}" for m in f]
    assert not new, "targets newly missed (regressions):\n" + "\n".join(new)
    assert not fixed, "targets now met: delete them from fixtures/known_misses.yaml:\n" + "\n".join(fixed)


def test_the_known_misses_file_is_checked(tmp_path):
    from mufric_ecu.errors import ConfigError

    p = tmp_path / "k.yaml"
    p.write_text("song_t3_7: [wheels.fl.coverage]\n")
    with pytest.raises(ConfigError, match="must map metric paths"):
        load_known_misses(p)
