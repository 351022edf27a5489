"""The plant against CommonRoad's multi-body model (BMW 320i): RMS agreement within the issue's bounds."""

import pytest
import vehiclemodels  # noqa: F401  (a test extra, pyproject [test]: absent, the install is broken)

from mufric_ecu.sim.crosscheck import BOUNDS, CASES, compare_all  # noqa: E402


@pytest.fixture(scope="module")
def agreement():
    return compare_all()


@pytest.mark.parametrize("case", list(CASES))
def test_agreement_with_commonroad_multibody(agreement, case):
    for q, bound in BOUNDS.items():
        r = agreement[case][q]
        assert r["rel"] <= bound, f"{case} {q}: RMS {r['rms']:.4g} = {100 * r['rel']:.2f} % of range"


def test_the_manoeuvres_exercise_what_they_claim(agreement):
    # a cross-check of constant signals would prove nothing: each case moves its quantity
    assert agreement["straight_braking"]["vx"]["own_range"] > 10.0
    assert agreement["steady_cornering"]["ay"]["own_range"] > 3.0
    assert agreement["sine_steer"]["yaw_rate"]["own_range"] > 0.3
