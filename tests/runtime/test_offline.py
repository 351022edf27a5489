"""Offline replay: the service cycle over traces on a simulated clock."""

from pathlib import Path

import numpy as np
import pytest

from mufric_ecu.canio.candump import read_candump
from mufric_ecu.cli.main import main
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.constants import ST_DEGRADED, ST_INVALID, ST_NOT_OBSERVABLE, ST_VALID
from mufric_ecu.dbc import codec
from mufric_ecu.errors import ConfigError, TraceError
from mufric_ecu.estimation.layout import O_HI, O_STATUS, P_MU_LIN_MIN, S_LIN, S_U, SF_SCRATCH
from mufric_ecu.offline.decode import decode_outputs
from mufric_ecu.runtime.cycle import Cycle
from mufric_ecu.runtime.offline import replay_offline


def run(trace_path, profile="native", out=None):
    v = load_vehicle()
    c = Cycle(load_profile(profile, v), v)
    return replay_offline(read_candump(trace_path), c, out), c


def test_every_cycle_sends_valid_frames_and_braking_becomes_valid(native_trace, tmp_path):
    out = tmp_path / "o.log"
    res, c = run(native_trace, out=out)
    assert res.cycles >= 1499 and res.frames_in == 1500
    tr = read_candump(out, strict=True)
    table = decode_outputs(tr)
    st = codec.stats_of(table.cstate)
    # every output frame passes its own E2E CRC and counter checks
    assert int(table.cstate[:-1, codec.MS_REJECTED].sum()) == 0 and int(st[codec.CS_UNKNOWN_ID]) == 1500
    n_wheel = int((table.ids == 0x180).sum())
    assert n_wheel == res.cycles
    cols = {n: i for i, n in enumerate(table.columns)}
    status = table.values[table.ids == 0x180][:, cols["Status_FL"]]
    # cruising first (not observable), valid while braking with slip
    assert np.mean(status[100:450] == ST_NOT_OBSERVABLE) > 0.95
    assert np.mean(status[-300:] == ST_VALID) > 0.9
    est = table.values[table.ids == 0x180][-300:, cols["MuEst_FL"]]
    assert np.all(est > 0.3)


def test_offline_replay_is_deterministic(native_trace, tmp_path):
    run(native_trace, out=tmp_path / "a.log")
    run(native_trace, out=tmp_path / "b.log")
    assert (tmp_path / "a.log").read_bytes() == (tmp_path / "b.log").read_bytes()


def test_gap_in_inputs_turns_invalid_and_recovers(tmp_path, native_trace):
    lines = native_trace.read_text().splitlines()
    cut = lines[:500] + lines[700:]  # 200 ms without input frames
    p = tmp_path / "gap.log"
    p.write_text("\n".join(cut) + "\n")
    statuses = []
    v = load_vehicle()
    c = Cycle(load_profile("native", v), v)
    replay_offline(read_candump(p), c, None, on_cycle=lambda k, t, cy: statuses.append(int(cy.est.out[0, O_STATUS])))
    statuses = np.array(statuses)
    # the 10 ms timeout (10 missed periods) expires 10 cycles into the gap: INVALID within 10 more cycles
    gap = slice(500 + 10 + 10, 690)
    assert np.all(statuses[gap] == ST_INVALID)
    assert np.all(statuses[720:760] != ST_INVALID)  # back within 50 cycles of the inputs' return


def test_replay_cli_offline_with_a_config_runs_the_services_own_rates(native_trace, tmp_path, capsys):
    """--config: the daemon's output divisor and health rate, not the defaults (friction frames every 10th
    cycle, health at 5 Hz over the 1.5 s trace)."""
    from mufric_ecu.constants import ID_HEALTH, ID_MU_WHEEL

    cfg = tmp_path / "svc.yaml"
    cfg.write_text("bus: virtual:x\nprofile: native\nvehicle: bmw_320i\noutput_divisor: 10\nhealth_hz: 5\n"
                   "step_on: timer\n")
    out = tmp_path / "o.log"
    assert main(["replay", str(native_trace), "--offline", "--config", str(cfg), "-o", str(out)]) == 0
    tr = read_candump(out)
    ids = np.array([int.from_bytes(bytes(tr.frames.rows[i][:4]), "little") & 0x1FFFFFFF for i in range(tr.n)])
    n_wheel, n_health = int(np.sum(ids == ID_MU_WHEEL)), int(np.sum(ids == ID_HEALTH))
    cycles = int(capsys.readouterr().err.split(" cycles")[0].rsplit(" ", 1)[-1])
    assert abs(n_wheel - cycles / 10) <= 2, (n_wheel, cycles)
    assert abs(n_health - cycles / 200) <= 2, (n_health, cycles)


def test_replay_cli_offline_and_errors(native_trace, tmp_path, capsys):
    out = tmp_path / "o.log"
    assert main(["replay", str(native_trace), "--offline", "-o", str(out)]) == 0
    assert "x real time" in capsys.readouterr().err
    assert main(["replay", str(native_trace)]) == 2


def test_ford_log_replays_without_false_low(ford_logs):
    """Dry public road: no VALID/DEGRADED wheel ever reports an upper bound below 0.7."""
    for log in ford_logs[:2]:
        lows = []

        def check(k, t, cy, lows=lows):
            o = cy.est.out
            for w in range(4):
                if o[w, O_STATUS] in (ST_VALID, ST_DEGRADED) and o[w, O_HI] < 0.7:
                    lows.append((k, w, o[w, O_HI]))

        v = load_vehicle()
        c = Cycle(load_profile("ford_fusion_2017", v), v)
        res = replay_offline(read_candump(log), c, None, on_cycle=check)
        assert res.cycles > 5000 and not lows


def _by_frame_count(trace, step_on):
    """Per frame count: the wheels' first 7 outputs, then the utilisation and linear-model utilisation the brush
    inversion took (its rho = u / l gives the excitation)."""
    v = load_vehicle()
    c = Cycle(load_profile("native", v), v, step_on=step_on)
    store = {}
    sc = SF_SCRATCH

    def keep(k, t, cy):
        f = cy.est.state.f
        store.setdefault(int(cy.cstate[-1, codec.CS_FRAMES]), np.column_stack(
            [cy.est.out[:4, :7], f[sc + S_U:sc + S_U + 4], f[sc + S_LIN:sc + S_LIN + 4]]))

    replay_offline(trace, c, None, on_cycle=keep)
    return store


def test_sample_mode_steps_once_per_imu_frame_however_the_frames_bunch(native_trace):
    """Every fifth frame held back to its successor's receive time (two frames in one cycle, none in
    the one before): in the sample mode the estimator sees the same sample sequence, so its outputs
    after each frame equal the even trace's; the timer mode loses the held-back samples."""
    clean = read_candump(native_trace)
    bunched = read_candump(native_trace)
    t = bunched.frames.t_ns[:bunched.n]
    idx = np.arange(3, bunched.n - 1, 5)
    t[idx] = t[idx + 1]
    ref, got = _by_frame_count(clean, "auto"), _by_frame_count(bunched, "auto")
    common = sorted(set(ref) & set(got))
    assert len(common) > 1000
    # the same samples, up to the sample clock's reading of the late receive times (dt a few us off): values
    # within the DBC resolution wherever the statuses agree; a threshold on a per-sample slip (the
    # steady-state guard) may turn that into a one-cycle status difference, on a handful of frames at most
    # the excitation's gate (a linear-model utilisation of at least mu_lin_min) is such a threshold too
    v = load_vehicle()
    lin_min = Cycle(load_profile("native", v), v).est.params.p[P_MU_LIN_MIN]
    flips = [n for n in common if not np.array_equal(ref[n][:, 6], got[n][:, 6], equal_nan=True)
             or not np.array_equal(ref[n][:, 8] >= lin_min, got[n][:, 8] >= lin_min)]
    assert len(flips) <= 0.005 * len(common), flips
    same = [n for n in common if n not in flips and not np.isnan(ref[n][:, :7]).all()]
    worst = max(np.nanmax(np.abs(ref[n][:, :5] - got[n][:, :5])) for n in same)
    assert worst < 0.01
    # the excitation s solves rho = 1 - s + s^2/3 (brush, rho = u / l): for rho in [1/3, 1] |ds/drho| <= 3, and s is
    # constant outside it, so a few us of dt that move rho move s by up to 3 |d rho| (at a braking onset's small
    # l, 0.002 of utilisation moves it 0.03)
    exc_over = []
    for n in same:
        gated = ref[n][:, 8] >= lin_min  # below it both excitations are 0 (same gate on both: no flip)
        d_rho = np.zeros(4)
        d_rho[gated] = np.abs(ref[n][gated, 7] / ref[n][gated, 8] - got[n][gated, 7] / got[n][gated, 8])
        over = np.abs(ref[n][:, 5] - got[n][:, 5]) > 0.01 + 3.0 * np.nan_to_num(d_rho, nan=0.0)
        exc_over += [(n, ref[n][over, 5], got[n][over, 5])] if np.any(over) else []
    assert not exc_over, exc_over[:5]
    ref_t, got_t = _by_frame_count(clean, "timer"), _by_frame_count(bunched, "timer")
    worst_t = max(np.nanmax(np.abs(ref_t[n][:, :7] - got_t[n][:, :7])) for n in sorted(set(ref_t) & set(got_t))
                  if not np.isnan(ref_t[n][:, :7]).all())
    assert worst_t > 0.1


def test_sample_mode_only_where_the_imu_comes_at_the_cycle_rate():
    v = load_vehicle()
    assert Cycle(load_profile("native", v), v).trigger >= 0
    assert Cycle(load_profile("native", v), v, step_on="timer").trigger == -1
    fv = load_vehicle("ford_fusion_2017")
    assert Cycle(load_profile("ford_fusion_2017", fv), fv).trigger == -1  # 50-100 Hz messages: held, timer mode
    with pytest.raises(ConfigError, match="step_on"):
        Cycle(load_profile("native", v), v, step_on="imu")


@pytest.mark.parametrize("trace, profile, vehicle, tire", [
    ("fixtures/real/ford_fusion_2017/acc_on_going_at_50km_per_hour.candump.gz", "ford_fusion_2017",
     "ford_fusion_2017", False),  # 100/50 Hz inputs held by a 1 kHz cycle, a capture gap, faults
    ("fixtures/sim/split_mu_braking.log.gz", "native", "bmw_320i", False),  # 1 kHz inputs, torques, ABS
    ("fixtures/sim/tire_cornering_mu03.log.gz", "native", "bmw_320i", True),  # the in-tire source's frames
])
def test_block_replay_sends_the_frames_of_one_call_per_cycle(trace, profile, vehicle, tire, tmp_path):
    """The block path (cycles in njit, no callback) and one Python call per cycle: the same log byte for
    byte, the same per-cycle outputs, counts and faults."""
    from pathlib import Path

    from mufric_ecu.estimation.layout import O_FX, O_MU
    from mufric_ecu.estimation.tiresource import TireSourceConfig

    path = Path(__file__).resolve().parents[2] / trace
    v = load_vehicle(vehicle)
    tr = read_candump(path)
    cfg = TireSourceConfig() if tire else None
    per_call = []
    a = replay_offline(tr, Cycle(load_profile(profile, v), v, tire=cfg), tmp_path / "a.log",
                       on_cycle=lambda k, t, c: per_call.append(c.est.out[:, [O_MU, O_FX]].copy()))
    cb = Cycle(load_profile(profile, v), v, tire=cfg)
    b = replay_offline(tr, cb, tmp_path / "b.log", capture_cols=(O_MU, O_FX))
    assert a.cycles == b.cycles > 5000
    assert (a.frames_in, a.frames_out, a.faults_seen, a.status_counts) == \
        (b.frames_in, b.frames_out, b.faults_seen, b.status_counts)
    assert (tmp_path / "a.log").read_bytes() == (tmp_path / "b.log").read_bytes()
    assert np.array_equal(np.array(per_call), b.captured, equal_nan=True)
    assert np.isfinite(b.captured[:, :4, 1]).mean() > 0.5  # forces were computed: not only NaN compared
    assert b.outputs is not None and b.outputs.n == b.frames_out


def test_a_stray_timestamp_hours_away_is_refused_with_a_clear_error(tmp_path):
    """One line stamped years away from the others (a logger's clock before it synchronised) would make the
    replay run a cycle per millisecond through years of silence (and allocate for them): refused, naming the
    gap."""
    src = Path(__file__).resolve().parents[2] / "fixtures" / "sim" / "steady_cruise.log.gz"
    import gzip

    lines = gzip.decompress(src.read_bytes()).decode("ascii").splitlines()
    first = lines[0].split(")", 1)[1]
    p = tmp_path / "stray.log"
    p.write_text("\n".join(lines[:2000]) + "\n(100000000.000100)" + first + "\n")
    v = load_vehicle()
    with pytest.raises(TraceError, match="h without a frame"):
        replay_offline(read_candump(p), Cycle(load_profile("native", v), v))
    assert main(["replay", str(p), "--offline", "-o", str(tmp_path / "o.log")]) == 1
