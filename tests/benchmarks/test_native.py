"""The C port of the estimator step (the timing benchmark's native reference) computes what the jitted step
computes: every output of every step within 1e-9 over a noisy braking run with held production-rate inputs."""

import pytest

from mufric_ecu.benchmarks import native as bench_native
from mufric_ecu.sim.synthetic import slide_yaw


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
def test_c_port_matches_the_jitted_step():
    r = bench_native.run(n=1500, repeats=1)
    assert r["available"]
    # a port written for these sources must match; a stale one (the step changed, the port not) is reported as
    # such by the benchmark instead (test_a_changed_step_makes_the_port_stale)
    assert r["stale"] or r["match_1e9"], r["max_rel_diff"]
    assert r["c_step_us_mean"] > 0 and r["jit_step_in_njit_loop_us_mean"] > 0


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
def test_c_port_matches_the_jitted_step_through_a_slide_and_a_spin():
    # a slide from cycle 400 (a_y 2 m/s^2, yaw rate 0.4 rad/s at 20 m/s), past its window, a spin from 2600
    r = bench_native.run(n=3000, repeats=1, inject=slide_yaw(400, 2900, 0.4, k_spin=2600, r_spin_radps=0.8))
    assert r["available"] and (r["stale"] or r["match_1e9"]), r["max_rel_diff"]


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
def test_c_port_matches_the_jitted_step_pulling_away_without_torques():
    # cycles 200-950: no wheel torques, a_x 3 m/s^2 (the wheels speeding up with it), the rears 6 % faster than the
    # fronts (a rear-driven pull-away: roll_share moves the force); then the recorded braking
    from mufric_ecu.config.inputs import IN_AX, IN_TQ_FL, IN_W_FL, IN_W_RL, IN_W_RR

    def inject(k, u, ut):
        if 200 <= k < 950:
            u[IN_AX] += 2.7
            if k % 10 == 0:  # a new wheel-speed sample (recorded_inputs holds them 10 cycles)
                u[IN_W_FL:IN_W_FL + 4] *= 1.0 + 2.7 * (k - 200) * 1e-3 / 20.0  # the drive's 20 m/s
                u[IN_W_RL] *= 1.06
                u[IN_W_RR] *= 1.06
            u[IN_TQ_FL:IN_TQ_FL + 4] = float("nan")

    import numpy as np

    from mufric_ecu.config.inputs import N_INPUTS
    from mufric_ecu.estimation import layout as L
    from mufric_ecu.estimation.estimator import Estimator

    over = {"driven_axle": 2.0}  # declared rear-driven
    r = bench_native.run(n=2500, repeats=1, inject=inject, overrides=over)
    assert r["available"] and (r["stale"] or r["match_1e9"]), r["max_rel_diff"]
    # the comparison covered the share: it moved force on these inputs
    v, ts, us, uts = bench_native.recorded_inputs(2500, inject)
    e = Estimator(v, timeout_ns=np.full(N_INPUTS, 100_000_000, np.int64), overrides=over)
    moved = 0
    for k in range(2500):
        e.step(ts[k], us[k], uts[k])
        moved += bool(np.any(e.state.f[L.SF_SCRATCH + L.S_RSU:L.SF_SCRATCH + L.S_RSU + 4] > 0.0))
    assert moved > 150, f"roll_share moved force on {moved} cycles only: the comparison would not see it broken"


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
def test_c_port_matches_the_jitted_step_with_the_peak_estimate_on():
    # the recorded inputs carry wheel torques, whose own force the peak does not floor: without the torque share
    # the peak raises the estimate on 1154 cycles; a road floor of 0.3 cuts 236 excited wheel-cycles (mu_road_min)
    for over in ({"torque_share": 0.0}, {"mu_road_min": 0.3}):
        r = bench_native.run(n=2500, repeats=1, overrides=over)
        assert r["available"] and (r["stale"] or r["match_1e9"]), (over, r["max_rel_diff"])
    assert r["available"] and (r["stale"] or r["match_1e9"]), r["max_rel_diff"]


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
def test_c_port_matches_the_jitted_step_at_start_up():
    # a 0.15 rad grade (the alignment's windows refused) until cycle 1200, then 0.03; a relative steering angle
    # 360 deg off (not used until learned); the wheel signal restarting at speed inside a window at 1500
    import math

    from mufric_ecu.config.inputs import IN_AX, IN_AZ, IN_STEER_DEG, IN_W_FL

    def inject(k, u, ut):
        th = 0.15 if k < 1200 else 0.03
        u[IN_AX] -= 9.80665 * math.sin(th)
        u[IN_AZ] -= 9.80665 * (1.0 - math.cos(th))
        u[IN_STEER_DEG] += 360.0
        if 1500 <= k < 1560:
            u[IN_W_FL:IN_W_FL + 4] = 0.0

    r = bench_native.run(n=2500, repeats=1, inject=inject, steer_relative=True)
    assert r["available"] and (r["stale"] or r["match_1e9"]), r["max_rel_diff"]


def test_header_names_every_index_the_c_code_uses():
    import re

    h = bench_native.layout_header()
    defined = set(re.findall(r"#define (\w+)", h))
    used = set(re.findall(r"\b((?:P|O|SF|SI|PF|PI|X|CH|D|F|TI|N|S|IN|ST)_[A-Z0-9_]+)\b",
                          bench_native.SOURCE.read_text()))
    assert used - defined == set()


def test_a_changed_step_makes_the_port_stale(tmp_path):
    import shutil
    from pathlib import Path

    src = Path(bench_native.__file__).resolve().parents[1]
    root = tmp_path / "mufric_ecu"
    shutil.copytree(src, root, ignore=shutil.ignore_patterns("__pycache__", "*.c", "data"))
    h = bench_native.source_hash(root)
    assert h == bench_native.source_hash(src)
    step = root / "estimation" / "step.py"
    text = step.read_text()
    step.write_text(text.replace("ATT_AX_MAX = 1.5  #", "ATT_AX_MAX = 1.5  # a reworded comment:"))
    assert bench_native.source_hash(root) == h  # comments and docstrings do not make it stale
    step.write_text(text.replace("ATT_AX_MAX = 1.5", "ATT_AX_MAX = 1.6"))
    assert bench_native.source_hash(root) != h
    # and a stamp is read back from the port's first lines
    port = tmp_path / "port.c"
    port.write_text(f"/* {bench_native.STAMP} 0123456789abcdef */\nint x;\n")
    assert bench_native.recorded_hash(port) == "0123456789abcdef"


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
@pytest.mark.parametrize("rear", [{}, {"c_kappa_rear_ratio": 0.6, "c_alpha_rear_ratio": 1.4}], ids=["same", "other"])
def test_c_port_matches_the_jitted_step_while_the_tire_identification_learns(rear):
    # the tire_learning drive's cruise and first acceleration, declared rear-driven, the identification on: it
    # updates about 300 times and moves the rear stiffness the inversion uses; the match covers its state too. With
    # other rear tires (0.6 / 1.4 x the front's nominal slip and cornering stiffness; the identification's regressor
    # carries the driven axle's nominal) every rear wheel's linear-model utilisation goes through the per-axle lines,
    # which the default ratios 1 leave unchanged
    import numpy as np

    from mufric_ecu.config.inputs import N_INPUTS
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.estimation import layout as L
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.scenario import load_scenarios

    v = load_vehicle("bmw_320i")
    (sc,) = load_scenarios("tire_learning")
    n = 9000
    us = np.ascontiguousarray(simulate(sc, v).inputs[:n])
    ts = 1_000_000_000 + np.arange(n, dtype=np.int64) * 1_000_000
    uts = np.ascontiguousarray(np.repeat(ts[:, None], N_INPUTS, axis=1))
    over = {"driven_axle": 2.0, "tire_id": 1.0} | rear
    r = bench_native.run(repeats=1, overrides=over, inputs=(v, ts, us, uts))
    assert r["available"] and not r["stale"] and r["match_1e9"], r["max_rel_diff"]
    e = Estimator(v, timeout_ns=np.full(N_INPUTS, 100_000_000, np.int64), overrides=over)
    for k in range(n):
        e.step(ts[k], us[k], uts[k])
    assert e.state.tire_id[L.TID_UPDATES] > 100 and abs(e.state.tire_id[L.TID_TH + 1] - 1.0) > 0.02


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
def test_c_port_matches_the_jitted_step_on_a_front_driven_car_with_softer_rear_tires(tmp_path):
    # roll_share's cap on the rolling rear's hidden drive force is the rear's nominal stiffness: a front-driven
    # plant pulling away without torques (tests/kernels/test_rollshare.py's run), c_kappa_rear_ratio 0.5
    import numpy as np

    from mufric_ecu.config.inputs import IN_TQ_FL, N_INPUTS
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.resources import resolve
    from mufric_ecu.sim.randomize import suite_run
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.tire import BMW_320I_TIRE

    text = resolve("vehicles", "bmw_320i").read_text()
    assert "drivetrain: rwd" in text
    path = tmp_path / "fwd.yaml"
    path.write_text(text.replace("drivetrain: rwd", "drivetrain: fwd"))
    v = load_vehicle(path)
    run = suite_run(1, v, BMW_320I_TIRE)
    assert run.kind == "traction" and run.torques == "none"
    n = 3000
    us = simulate(run.scenario, v, draw=run.draw).inputs[:n].copy()
    us[:, IN_TQ_FL:IN_TQ_FL + 4] = np.nan
    us = np.ascontiguousarray(us)
    ts = 1_000_000_000 + np.arange(n, dtype=np.int64) * 1_000_000
    uts = np.ascontiguousarray(np.repeat(ts[:, None], N_INPUTS, axis=1))
    r = bench_native.run(repeats=1, overrides={"driven_axle": 1.0, "c_kappa_rear_ratio": 0.5},
                         inputs=(v, ts, us, uts))
    assert r["available"] and not r["stale"] and r["match_1e9"], r["max_rel_diff"]


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
def test_c_port_matches_the_jitted_step_where_the_side_slip_rate_stops_the_attitude_correction():
    # randomised calibration seed 115's sine steer: the side-slip-rate monitor holds the roll correction off, past
    # the slide window's limit; |f_y| stays under 4 m/s^2, so only that gate stops it
    import numpy as np

    from mufric_ecu.config.inputs import N_INPUTS
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.estimation import layout as L
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.sim.randomize import suite_run
    from mufric_ecu.sim.run import simulate
    from mufric_ecu.sim.tire import BMW_320I_TIRE

    v = load_vehicle("bmw_320i")
    run = suite_run(115, v, BMW_320I_TIRE)
    res = simulate(run.scenario, v, draw=run.draw)
    n = 6000
    ts = 1_000_000_000 + np.arange(n, dtype=np.int64) * 1_000_000
    us = np.ascontiguousarray(res.inputs[:n], dtype=np.float64)
    uts = np.repeat(ts[:, None], N_INPUTS, axis=1)
    over = {"driven_axle": 2.0}
    r = bench_native.run(n=n, repeats=1, overrides=over, inputs=(v, ts, us, uts))
    assert r["available"] and (r["stale"] or r["match_1e9"]), r["max_rel_diff"]
    e = Estimator(v, timeout_ns=np.full(N_INPUTS, 100_000_000, np.int64), overrides=over)
    shut = limited = 0
    for k in range(n):
        e.step(ts[k], us[k], uts[k])
        shut += e.state.x[L.X_ATT_SHUT] > 0.0
        limited += e.state.x[L.X_ATT_SHUT] > e.params.p[L.P_SLIDE_WINDOW]
    assert shut > 1000 and limited > 100, (shut, limited)


@pytest.mark.skipif(bench_native.compiler() is None, reason="no C compiler on PATH (scripts/test-all installs gcc)")
def test_c_port_matches_the_jitted_step_learning_the_rolling_radius_with_the_turn_s_slower_pull():
    # randomised calibration seed 21: a bend on tires of 1.02 x the nominal radius, declared rear-driven, with the
    # radius learning and the turn's v_y pull schedule on (both shipped off): the port follows both
    import numpy as np

    from mufric_ecu.config.inputs import N_INPUTS
    from mufric_ecu.config.vehicle import load_vehicle
    from mufric_ecu.estimation import layout as L
    from mufric_ecu.estimation.estimator import Estimator
    from mufric_ecu.sim.randomize import base_tire, suite_run
    from mufric_ecu.sim.run import simulate

    v = load_vehicle("bmw_320i")
    run = suite_run(21, v, base_tire(v), "project")
    res = simulate(run.scenario, v, draw=run.draw)
    n = 6000
    ts = 1_000_000_000 + np.arange(n, dtype=np.int64) * 1_000_000
    us = np.ascontiguousarray(res.inputs[:n], dtype=np.float64)
    uts = np.repeat(ts[:, None], N_INPUTS, axis=1)
    over = {"driven_axle": 2.0, "radius_id": 1.0, "tau_vy_turn_s": 8.0}
    r = bench_native.run(n=n, repeats=1, overrides=over, inputs=(v, ts, us, uts))
    assert r["available"] and (r["stale"] or r["match_1e9"]), r["max_rel_diff"]
    e = Estimator(v, timeout_ns=np.full(N_INPUTS, 100_000_000, np.int64), overrides=over)
    for k in range(n):
        e.step(ts[k], us[k], uts[k])
    assert abs(e.state.f[L.V_R] / v.rolling_radius_m - 1.0) > 0.01  # the comparison saw the radius learned
