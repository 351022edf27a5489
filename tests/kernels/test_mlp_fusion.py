"""Song's network against a hand-computed forward pass; fusion statuses and bounds."""

import json
import math

import numpy as np
import pytest

from mufric_ecu.constants import ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from mufric_ecu.estimation.model import LAYERS, load_model, write_model
from mufric_ecu.kernels.brush import brush_invert
from mufric_ecu.kernels.fusion import fusion_road, fusion_wheel
from mufric_ecu.kernels.mlp import mlp_forward, mlp_size
from mufric_ecu.reference import kernels as R
from mufric_ecu.resources import data_dir


def test_mlp_hand_computed_tiny_network():
    # n_in=2, h1=2, h2=1: weights chosen so every step can be done by hand
    n, h1, h2 = 2, 2, 1
    w1 = [1.0, 0.0, 0.5, -0.5]
    b1 = [0.0, 0.1]
    w2 = [2.0, -1.0]
    b2 = [0.0]
    w3 = [1.5]
    b3 = [-0.2]
    xmin, xmax = [0.0, -2.0], [10.0, 2.0]
    yr = [0.0, 1.0]
    nn = np.array(w1 + b1 + w2 + b2 + w3 + b3 + xmin + xmax + yr)
    assert nn.size == mlp_size(n, h1, h2)
    x = np.array([5.0, 1.0])  # normalised: [0.0, 0.5]
    a1 = [math.tanh(0.0), math.tanh(0.5 * 0.0 - 0.5 * 0.5 + 0.1)]
    a2 = math.tanh(2.0 * a1[0] - 1.0 * a1[1])
    yn = 1.5 * a2 - 0.2
    expected = (yn + 1.0) / 2.0 * 1.0 + 0.0
    assert mlp_forward(nn, n, h1, h2, x, 0.1, np.zeros(8)) == pytest.approx(expected, rel=1e-14)
    assert math.isnan(mlp_forward(nn, n, h1, h2, np.array([np.nan, 1.0]), 0.1, np.zeros(8)))
    # outside the training range: x0 = 10.4 is normalised 1.08 (inside 1 + 0.1), 10.6 is 1.12 (outside)
    assert math.isfinite(mlp_forward(nn, n, h1, h2, np.array([10.4, 1.0]), 0.1, np.zeros(8)))
    assert math.isnan(mlp_forward(nn, n, h1, h2, np.array([10.6, 1.0]), 0.1, np.zeros(8)))
    assert math.isnan(mlp_forward(nn, n, h1, h2, np.array([5.0, -2.3]), 0.1, np.zeros(8)))
    assert math.isfinite(mlp_forward(nn, n, h1, h2, np.array([10.6, 1.0]), 0.2, np.zeros(8)))


@pytest.mark.parametrize("name", ["song_mlp_bmw_320i.PROVISIONAL-untrained.json", "song_mlp_bmw_320i.json"])
def test_mlp_matches_reference_on_the_shipped_models(name):
    m = load_model(data_dir("models") / name)
    lo, hi = m.flat[-26:-14], m.flat[-14:-2]  # x_min, x_max (kernels/mlp.py layout)
    rng = np.random.default_rng(0)
    n_nan = 0
    for _ in range(200):
        x = lo + (hi - lo) * rng.uniform(-0.2, 1.2, 12)  # normalised -1.4 .. 1.4: some outside the margin
        ours = mlp_forward(m.flat, *m.shape, x, 0.1, np.zeros(40))
        ref = R.mlp_forward(m.flat, *m.shape, x, 0.1)
        n_nan += math.isnan(ours)
        assert math.isnan(ours) == math.isnan(ref)
        if not math.isnan(ref):
            assert ours == pytest.approx(ref, rel=1e-12)
    assert 0 < n_nan < 200


def test_model_file_errors_are_clear(tmp_path):
    from mufric_ecu.errors import ModelError

    src = data_dir("models") / "song_mlp_bmw_320i.PROVISIONAL-untrained.json"
    d = json.loads(src.read_text())
    with pytest.raises(ModelError, match="not found"):
        load_model(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ModelError, match="cannot read"):
        load_model(tmp_path / "bad.json")
    for key, val, match in (("layers", [12, 8, 1], "layers"), ("inputs", list(reversed(d["inputs"])), "input order"),
                            ("W2", [[0.0] * 10] * 9, "shape"), ("b1", [float("nan")] * 10, "non-finite"),
                            ("format", "other", "not a mufric-song-mlp"), ("trained", "yes", "'trained'")):
        dd = dict(d)
        dd[key] = val
        p = tmp_path / f"{key}.json"
        p.write_text(json.dumps(dd).replace("NaN", "NaN"))
        with pytest.raises(ModelError, match=match):
            load_model(p)


def test_write_then_load_round_trip(tmp_path):
    n, h1, h2, _ = LAYERS
    rng = np.random.default_rng(1)
    parts = [rng.normal(size=s) for s in ((h1, n), (h1,), (h2, h1), (h2,), (1, h2), (1,))]
    write_model(tmp_path / "m.json", *parts, np.zeros(n), np.ones(n), [0, 1.2], trained=True)
    m = load_model(tmp_path / "m.json")
    assert m.trained and np.array_equal(m.flat[:h1 * n], parts[0].ravel())


C = dict(eps_min=0.6, lin_min=0.04, mu_max=1.3, util=0.05, hi_util=0.2, hi_slip=0.5, slide=1.45, sigma_pk=0.2,
         hold=2.0, widen=0.1)
ARGS = tuple(C[k] for k in ("eps_min", "lin_min", "mu_max", "util", "hi_util", "hi_slip", "slide", "sigma_pk", "hold",
                            "widen"))


def wheel(u, lin, sigma=0.05, held=math.nan, age=99.0, gate=True, degraded=False, mu_nn=math.nan, w_nn=0.0):
    eps, mu_a = brush_invert(u, lin)
    ours = fusion_wheel(u, eps, mu_a, lin, sigma, mu_nn, w_nn, gate, degraded, held, age, *ARGS)
    ref = R.fusion_wheel(u, eps, mu_a, lin, sigma, mu_nn, w_nn, gate, degraded, held, age, C)
    assert ours == pytest.approx(ref, nan_ok=True)
    return ours


def test_fusion_wheel_not_observable_in_the_linear_range_with_wide_bounds():
    mu, lo, hi, st, held, obs = wheel(0.05, 0.05)  # the tire makes its linear force: no saturation seen
    assert st == ST_NOT_OBSERVABLE and math.isnan(mu) and lo == pytest.approx(0.0) and hi == 1.3 and not obs


def test_fusion_wheel_valid_near_the_limit_and_bounds_bracket_the_brush_friction():
    # a brush tire on mu = 0.5 at s = 0.8 of its sliding slip: l = 3 mu s, u = l (1 - s + s^2 / 3)
    mu_true, s = 0.5, 0.8
    lin = 3 * mu_true * s
    u = lin * (1 - s + s * s / 3)
    mu, lo, hi, st, held, obs = wheel(u, lin)
    assert st == ST_VALID and obs and held == mu
    assert mu == pytest.approx(mu_true, rel=1e-9)
    assert lo == pytest.approx(u - 0.05) and lo < mu_true < hi
    # the upper bound is the inversion with pessimistic inputs; here those reach the linear range: mu_max
    assert math.isnan(brush_invert(u + 0.2, lin * 0.5)[1]) and hi == 1.3
    # a tire sliding well beyond its sliding slip gives a narrow upper bound: mu = 0.3, l = 3
    mu3, lo3, hi3, st3, *_ = wheel(0.3, 3.0, sigma=0.15)
    assert mu3 == pytest.approx(0.3) and hi3 == pytest.approx(brush_invert(0.5, 1.5)[1]) and hi3 < 0.6
    # one second later in the linear range: held, upper bound est + hi_util + widen * 1 s, lower from u now
    mu2, lo2, hi2, st2, _, obs2 = wheel(0.02, 0.02, held=held, age=1.0)
    assert st2 == ST_VALID and not obs2 and mu2 == pytest.approx(mu_true)
    assert lo2 == pytest.approx(0.0) and hi2 == pytest.approx(mu_true + 0.2 + 0.1)
    # past the hold time: not observable again
    assert wheel(0.02, 0.02, held=held, age=2.5)[3] == ST_NOT_OBSERVABLE


def test_held_estimate_never_above_what_the_tire_shows_now():
    # held 1.0, but the tire now saturates at 0.3 (sliding): the evidence caps the held value
    mu, lo, hi, st, *_ = wheel(0.3, 3.0, sigma=0.1, held=1.0, age=0.5)
    assert hi < 1.0 and mu <= hi


def test_a_held_estimate_below_what_the_tire_uses_now_ends_the_hold():
    """Randomised calibration seed 61: a bend through a 0.40 patch on a 0.94 road; past the patch the held 0.29
    capped the upper bound near 0.75 while the tire already used 0.42 (false lows for 1.3 s), and once the bound
    was freed the front right read VALID 0.27-0.39 on 0.94 for 2 s (the held value, then the lower bound; a tire in its
    linear range). The
    tire now using more than was held refutes the value: the hold ends, NOT_OBSERVABLE within [u - margin, mu_max]."""
    held = 0.29
    mu, lo, hi, st, held_out, obs = wheel(0.42, 0.42, held=held, age=0.3)  # linear range: the inversion says mu_max
    assert st == ST_NOT_OBSERVABLE and not obs and math.isnan(held_out) and math.isnan(mu)
    assert lo == pytest.approx(0.37) and hi == 1.3
    # a held value the tire does not contradict is kept with its bound: est + hi_util + widen x age
    mu2, lo2, hi2, st2, held2, _ = wheel(0.30, 0.30, held=held, age=0.3)
    assert st2 == ST_VALID and held2 == held
    assert lo2 == pytest.approx(0.25) and mu2 == pytest.approx(held) and hi2 == pytest.approx(held + 0.2 + 0.03)
    # the lower bound at the held value still holds it; just above, it is refuted
    mu3, lo3, _, st3, held3, _ = wheel(0.335, 0.335, held=held, age=0.3)
    assert lo3 < held and st3 == ST_VALID and mu3 == held and held3 == held
    mu4, lo4, _, st4, held4, _ = wheel(0.345, 0.345, held=held, age=0.3)
    assert lo4 > held and st4 == ST_NOT_OBSERVABLE and math.isnan(held4)


def test_sliding_past_the_peak_widens_the_upper_bound():
    # a locked wheel (sigma 1) sliding at 0.7: the peak can be up to slide_ratio x higher
    mu, lo, hi, st, *_ = wheel(0.7, 20.0, sigma=1.0)
    assert st == ST_VALID and mu == pytest.approx(0.7) and hi == pytest.approx(min(1.45 * 0.7 + 0.2, 1.3))
    # the same utilisation at a slip before the peak: no widening beyond the inversion's bound
    assert wheel(0.7, 20.0, sigma=0.1)[2] < hi


def test_fusion_never_below_utilised_friction_and_invalid_on_nan():
    mu, lo, hi, st, *_ = wheel(0.9, 3.0)
    assert mu >= 0.85 and lo >= 0.85 and hi >= mu
    assert wheel(math.nan, 1.5)[3] == ST_INVALID
    # below v_min (gate off) the slips mean nothing: not observable, no upper-bound claim
    mu, lo, hi, st, *_ = wheel(0.5, 1.0, gate=False)
    assert st == ST_NOT_OBSERVABLE and hi == 1.3


def test_fusion_road_and_reference():
    tab = np.full((5, 4), np.nan)
    tab[:4, 0] = [0.4, 0.5, np.nan, np.nan]
    tab[:4, 1] = [0.3, 0.4, 0.1, 0.0]
    tab[:4, 2] = [0.55, 0.65, 1.3, 1.3]
    tab[:4, 3] = [ST_VALID, ST_VALID, ST_NOT_OBSERVABLE, ST_INVALID]
    ours = fusion_road(tab, 0, 1, 2, 3, 1.3)
    ref = R.fusion_road(tab[:4, 0], tab[:4, 1], tab[:4, 2], tab[:4, 3], 1.3)
    assert ours == pytest.approx(ref, nan_ok=True)
    assert ours[0] == pytest.approx(0.45) and ours[4] != ST_VALID  # one wheel invalid: degraded
    tab[:4, 3] = ST_INVALID
    assert fusion_road(tab, 0, 1, 2, 3, 1.3)[4] == ST_INVALID
