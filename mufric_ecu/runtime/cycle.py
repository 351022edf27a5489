"""The service's cycle: drained frames -> decode -> estimator step -> encode, in one njit call.

``Cycle`` allocates every array once (codec tables and states, estimator, output frames); the
live service and the offline replay both call ``Cycle.run`` so that they share the cycle code.
"""

import math

import numpy as np

from .. import __version__
from ..canio.frames import FRAME_BYTES
from ..canio.mmsg import IO_N_SEND, UNSUPPORTED, MmsgIO, mmsg_drain, mmsg_send, same_buffer
from ..config.inputs import IN_AX, N_INPUTS
from ..constants import (
    F_AZ_MISSING,
    F_CORE_MISSING,
    F_PITCH_MISSING,
    F_ROLL_MISSING,
    F_STEER_MISSING,
    F_STEER_UNLEARNED,
    F_TIRE_CHANGED,
    F_TORQUE_IMPLAUSIBLE,
    F_WHEEL_MISSING,
    FAULT_INPUT_MISSING,
    FAULT_OPTIONAL_MISSING,
    FAULT_RATE_MISMATCH,
    FAULT_STEER_OFFSET,
    FAULT_TIRE_CHANGED,
    FAULT_TORQUE_IMPLAUSIBLE,
    FAULT_WHEEL_MISSING,
    ST_INVALID,
    SVC_RUNNING,
)
from ..dbc import codec
from ..dbc.database import native_dbc
from ..dbc.layout import (
    M_PERIOD_NS,
    M_TIMEOUT_NS,
    SIG_MSG,
    SIG_SLOT,
    MessageEntry,
    SignalEntry,
    build_layout,
    counter_signal,
    e2e_of,
)
from ..errors import ConfigError
from ..estimation.estimator import Estimator
from ..estimation.layout import (
    D_FAULTS,
    D_FAULTS_SINCE,
    D_SVC_SINCE,
    O_CONF,
    O_EXC,
    O_HI,
    O_LO,
    O_MU,
    O_STATUS,
    O_UX,
    O_UY,
    P_MU_MAX,
    ROAD,
)
from ..estimation.step import estimator_step
from ..estimation.tiresource import (
    NoTireSource,
    TireSource,
    TireSourceConfig,
    tire_frame,
    tire_update,
    tire_views,
)
from ..jit import borrowed, flat, njit
from . import arena as A
from .service_config import STEP_ON

OUTPUT_MESSAGES = ("MUFRIC_MU_WHEEL", "MUFRIC_MU_ROAD", "MUFRIC_HEALTH")
N_FRICTION_MSGS = 2  # MU_WHEEL and MU_ROAD: every output cycle; HEALTH at its own rate
WHEELS = ("FL", "FR", "RL", "RR")
# per-wheel output signal -> estimator output column
_WHEEL_COLS = {"MuEst": O_MU, "MuLo": O_LO, "MuHi": O_HI, "MuUtilX": O_UX, "MuUtilY": O_UY, "Excitation": O_EXC,
               "Status": O_STATUS}
_ROAD_COLS = {"MuRoad": O_MU, "MuRoadLo": O_LO, "MuRoadHi": O_HI, "MuRoadConf": O_CONF, "MuRoadStatus": O_STATUS}
# omap kinds (K_FAULTS: the health frame's ActiveFaults, which the cycle ORs with the estimator's faults)
K_PLAIN, K_ZERO_IF_NAN, K_STATUS, K_FAULTS = 0, 1, 2, 3


def output_layout():
    """Codec tables of the output messages (every signal, slot per signal) and the map from
    estimator outputs to their slots: omap rows (slot, est_row, est_col, kind); slots of the health
    message are filled from Python (``health_slots``)."""
    db = native_dbc()
    entries, omap, health_slots, slot = [], [], {}, 0
    for name in OUTPUT_MESSAGES:
        msg = db.get_message_by_name(name)
        sigs = []
        for s in msg.signals:
            if s.name == "Counter":
                sigs.append(SignalEntry(s, -1))
                continue
            sigs.append(SignalEntry(s, slot))
            base, _, wheel = s.name.partition("_")
            if name == "MUFRIC_MU_WHEEL" and base in _WHEEL_COLS:
                col = _WHEEL_COLS[base]
                kind = K_STATUS if base == "Status" else (K_ZERO_IF_NAN if base == "Excitation" else K_PLAIN)
                omap.append((slot, WHEELS.index(wheel), col, kind))
            elif name == "MUFRIC_MU_ROAD" and s.name in _ROAD_COLS:
                col = _ROAD_COLS[s.name]
                kind = K_STATUS if col == O_STATUS else (K_ZERO_IF_NAN if col == O_CONF else K_PLAIN)
                omap.append((slot, ROAD, col, kind))
            elif name == "MUFRIC_HEALTH" and s.name != "CRC":
                health_slots[s.name] = slot
                if s.name == "ActiveFaults":
                    omap.append((slot, 0, 0, K_FAULTS))
            slot += 1
        prof, did = e2e_of(msg)
        entries.append(MessageEntry(msg, tuple(sigs), counter_signal(msg), prof, did))
    return build_layout(entries), np.array(omap, dtype=np.int64), health_slots


@njit
def slot_messages(sig_i, n_inputs, out):
    """out[k]: the message row carrying logical input k (-1: absent)."""
    for k in range(n_inputs):
        out[k] = -1
    for s in range(sig_i.shape[0]):
        slot = sig_i[s, SIG_SLOT]
        if 0 <= slot < n_inputs:
            out[slot] = sig_i[s, SIG_MSG]


@njit
def _input_times(cstate, slot_msg, u_t_ns):
    """Each input's sample time: its message's; 0 (never: the input is missing) where the profile has no
    message for it or the message does not come at its declared rate (its values would be filtered with
    time constants of another rate)."""
    for k in range(u_t_ns.shape[0]):
        m = slot_msg[k]
        u_t_ns[k] = cstate[m, codec.MS_SAMPLE_T_NS] if m >= 0 and cstate[m, codec.MS_RATE_BAD] == 0 else 0


@njit(inline="always")
def _step(t_ns, u, u_t_ns, pf, pi, sf, si, est_out, diag):
    """One estimator step; its faults also join those since the last health frame."""
    faults = estimator_step(t_ns, u, u_t_ns, pf, pi, sf, si, est_out, diag)
    diag[D_FAULTS_SINCE] = np.int64(diag[D_FAULTS_SINCE]) | faults


@njit
def health_faults(est_faults):
    """The health frame's ActiveFaults bits (constants.FAULT_*) that the estimator's fault bits mean."""
    f = 0
    if est_faults & F_CORE_MISSING:
        f |= FAULT_INPUT_MISSING
    if est_faults & (F_AZ_MISSING | F_ROLL_MISSING | F_PITCH_MISSING | F_STEER_MISSING):
        f |= FAULT_OPTIONAL_MISSING
    if est_faults & F_WHEEL_MISSING:
        f |= FAULT_WHEEL_MISSING
    if est_faults & F_TORQUE_IMPLAUSIBLE:
        f |= FAULT_TORQUE_IMPLAUSIBLE
    if est_faults & F_STEER_UNLEARNED:
        f |= FAULT_STEER_OFFSET
    if est_faults & F_TIRE_CHANGED:
        f |= FAULT_TIRE_CHANGED
    return f


@njit(inline="always")
def _frame_step(buf, base, t, trig, sig_i, sig_f, msg_i, u, cstate, slot_msg, u_t_ns, pf, pi, sf, si, est_out, diag):
    """Decode one vehicle frame; in the sample mode, step on it if it is the IMU's. True if stepped."""
    m = codec.decode_frame(buf, base, t, sig_i, sig_f, msg_i, u, cstate)
    if trig >= 0 and m == trig:
        _input_times(cstate, slot_msg, u_t_ns)
        _step(cstate[trig, codec.MS_SAMPLE_T_NS], u, u_t_ns, pf, pi, sf, si, est_out, diag)
        return True
    return False


@njit
def _frames_with_tire(buf, width, t_rx, n, trig, sig_i, sig_f, msg_i, u, cstate, slot_msg, u_t_ns, pf, pi, sf, si,
                      est_out, diag, t_sig_i, t_sig_f, t_msg_i, tf, ti):
    (values, t_cs, tmap, tp, asm, cur, rev, blk, buf_y, buf_g, buf_mom, buf_len, ring, t_out, mu_t, ts,
     use) = tire_views(tf, ti)
    stepped = False
    for i in range(n):
        if tire_frame(buf, i * width, t_rx[i], t_sig_i, t_sig_f, t_msg_i, values, t_cs, tmap, asm, cur, rev, blk, ts):
            continue
        stepped |= _frame_step(buf, i * width, t_rx[i], trig, sig_i, sig_f, msg_i, u, cstate, slot_msg, u_t_ns, pf,
                               pi, sf, si, est_out, diag)
    return stepped


@njit
def _tire_after_step(t_ns, est_out, tf, ti):
    (values, t_cs, tmap, tp, asm, cur, rev, blk, buf_y, buf_g, buf_mom, buf_len, ring, t_out, mu_t, ts,
     use) = tire_views(tf, ti)
    tire_update(t_ns, est_out, tp, asm, rev, buf_y, buf_g, buf_mom, buf_len, ring, t_out, mu_t, ts, use)


@njit
def cycle_run(frames, t_rx, n, t_ns, af, ai):
    """One cycle over the arena (runtime/arena.py; the controls say the trigger, how many output messages to
    encode, whether INVALID, whether with the in-tire source): ``_cycle`` on its regions. Returns the
    estimator's fault bits."""
    # the caller holds the arena and the frame buffer for the call: the regions' views need no reference counting
    frames, t_rx, af, ai = borrowed(frames), borrowed(t_rx), borrowed(af), borrowed(ai)
    return _arena_cycle(frames, t_rx, n, t_ns, af, ai)


@njit
def cycle_io_run(frames, t_rx, io, t_ns, af, ai):
    """``cycle_run`` with the raw link's receive and send inside the call (canio/mmsg.py): every pending frame
    drained into ``frames``/``t_rx`` (receive times: the kernel's, else ``t_ns``), the cycle, then the first
    ``io[IO_N_SEND]`` output frames sent. The frame count is left in ``io[IO_N]``. Returns the fault bits."""
    frames, t_rx, io, af, ai = borrowed(frames), borrowed(t_rx), borrowed(io), borrowed(af), borrowed(ai)
    n = mmsg_drain(io, frames, t_rx, t_ns)
    faults = _arena_cycle(frames, t_rx, n, t_ns, af, ai)
    mmsg_send(io, A.b2(ai, A.A_O_FRAMES), io[IO_N_SEND])
    return faults


@njit(inline="always")
def _arena_cycle(frames, t_rx, n, t_ns, af, ai):
    return _cycle(frames, t_rx, n, t_ns, _views(af, ai), ai[A.C_N_OUT], ai[A.C_INVALID] != 0)


@njit(inline="always")
def _views(af, ai):
    """The cycle's regions of the arena, as one tuple: taken once per call (once per block offline), handed to the
    inlined ``_cycle`` whole (a call's every array argument costs its marshalling, ~8 words each; more than ~30
    arguments cannot be inlined)."""
    return (ai[A.C_TRIG], ai[A.C_TIRE_ON] != 0, A.i2(ai, A.A_SIG_I), A.f2(af, ai, A.A_SIG_F), A.i2(ai, A.A_MSG_I),
            A.f1(af, ai, A.A_U), A.i2(ai, A.A_CSTATE), A.i1(ai, A.A_SLOT_MSG), A.i1(ai, A.A_U_T_NS),
            A.f1(af, ai, A.A_PF), A.i1(ai, A.A_PI), A.f1(af, ai, A.A_SF), A.i1(ai, A.A_SI), A.f2(af, ai, A.A_EST_OUT),
            A.f1(af, ai, A.A_DIAG), A.i2(ai, A.A_O_SIG_I), A.f2(af, ai, A.A_O_SIG_F), A.i2(ai, A.A_O_MSG_I),
            A.f1(af, ai, A.A_O_VALUES), A.i2(ai, A.A_O_CSTATE), A.i2(ai, A.A_OMAP), A.b2(ai, A.A_O_FRAMES),
            A.i2(ai, A.A_T_SIG_I), A.f2(af, ai, A.A_T_SIG_F), A.i2(ai, A.A_T_MSG_I), A.f1(af, ai, A.A_TF),
            A.i1(ai, A.A_TI))


V_EST_OUT, V_O_VALUES, V_O_FRAMES = 13, 18, 21  # their places in _views' tuple (cycle_block reads them)


@njit(inline="always")
def _cycle(frames, t_rx, n, t_ns, views, n_out, invalid):
    """One cycle on the arena's regions (``_views``). Returns the estimator's fault bits.

    Decodes ``n`` frames into ``u`` (each input's time: its message's sample time, the receive
    time without the bus jitter, codec.sample_clock_update) and advances the estimator:

    * timer mode (``trig`` < 0): one step at the cycle's time ``t_ns``, on the newest values;
    * sample mode (``trig``: the message row that carries the IMU at the cycle rate): one step
      per accepted frame of that message, at its sample time, on the values decoded up to it -
      frames bunched into one cycle by the bus or the scheduler are all used, and a cycle without
      one does not step, so the step sequence is the sample sequence, live as in replay. When
      that message has been silent for its timeout, the step runs on the cycle's time (so that
      the timeout is seen).

    With ``tire_on`` the in-tire source's frames (estimation/tiresource.py, state in ``tf``/``ti``)
    are filed into their wheels' revolutions instead, one revolution is processed and the source
    fused into the outputs.

    Then maps the outputs into the output messages' slots and encodes the first ``n_out`` output
    messages into ``o_frames``. With ``invalid`` the friction outputs are sent as INVALID / not
    available (start-up, shutdown, faults).
    """
    (trig, tire_on, sig_i, sig_f, msg_i, u, cstate, slot_msg, u_t_ns, pf, pi, sf, si, est_out, diag, o_sig_i, o_sig_f,
     o_msg_i, o_values, o_cstate, omap, o_frames, t_sig_i, t_sig_f, t_msg_i, tf, ti) = views
    buf = flat(frames)
    width = frames.shape[1]
    stepped = False
    if tire_on:
        stepped = _frames_with_tire(buf, width, t_rx, n, trig, sig_i, sig_f, msg_i, u, cstate, slot_msg, u_t_ns, pf,
                                    pi, sf, si, est_out, diag, t_sig_i, t_sig_f, t_msg_i, tf, ti)
    else:
        for i in range(n):
            stepped |= _frame_step(buf, i * width, t_rx[i], trig, sig_i, sig_f, msg_i, u, cstate, slot_msg, u_t_ns,
                                   pf, pi, sf, si, est_out, diag)
    if trig < 0 or (not stepped and cstate[trig, codec.MS_LAST_T_NS] < t_ns - msg_i[trig, M_TIMEOUT_NS]):
        _input_times(cstate, slot_msg, u_t_ns)
        _step(t_ns, u, u_t_ns, pf, pi, sf, si, est_out, diag)
        stepped = True
    faults = np.int64(diag[D_FAULTS])
    # a message off its declared rate in any cycle since the last health frame is in that frame: a mismatch
    # shorter than the health period does not vanish between two frames
    for m in range(cstate.shape[0] - 1):
        if cstate[m, codec.MS_RATE_BAD] != 0:
            diag[D_SVC_SINCE] = np.int64(diag[D_SVC_SINCE]) | FAULT_RATE_MISMATCH
            break
    if tire_on and stepped:
        # on the step's fresh outputs only: a cycle that re-sends must not fuse the fused outputs again
        _tire_after_step(t_ns, est_out, tf, ti)
    health = n_out > N_FRICTION_MSGS
    for j in range(omap.shape[0]):
        kind = omap[j, 3]
        if kind == K_FAULTS:
            # every estimator fault since the last health frame, with what the service set (link, timing):
            # a fault shorter than the health period does not vanish between two frames
            if health:
                f = health_faults(np.int64(diag[D_FAULTS_SINCE])) | np.int64(diag[D_SVC_SINCE])
                o_values[omap[j, 0]] = np.int64(o_values[omap[j, 0]]) | f
            continue
        v = est_out[omap[j, 1], omap[j, 2]]
        if invalid:
            v = math.nan
        if kind == K_STATUS:
            if not (v >= 0.0 and v <= ST_INVALID):  # the highest status code
                v = float(ST_INVALID)
        elif kind == K_ZERO_IF_NAN:
            if not math.isfinite(v):
                v = 0.0
        o_values[omap[j, 0]] = v
    codec.encode_frames(0, n_out, o_values, o_sig_i, o_sig_f, o_msg_i, o_frames, o_cstate)
    if health:
        diag[D_FAULTS_SINCE] = 0.0
        diag[D_SVC_SINCE] = 0.0
        for j in range(omap.shape[0]):
            if omap[j, 3] == K_FAULTS:
                o_values[omap[j, 0]] = 0.0  # the service sets its part again for the next frame
    return faults


@njit
def cycle_block(rows, t_rx, n, i, k, t0, period, k_stop, health_every, output_divisor, uptime_slot, state_slot, af,
                ai, cap_cols, out_rows, out_t, cyc_end, cyc_faults, cyc_status, cyc_cap):
    """Offline replay of cycles ``k`` .. ``k_stop - 1`` (or until the trace's ``n`` frames are consumed) in one
    call, the per-cycle work of runtime/offline.py without the interpreter between cycles: cycle k runs at
    t0 + (k + 1) period on the frames received up to it, exactly as ``cycle_run`` one call at a time (the
    arena's regions are taken once for the block).

    Writes per cycle (index c = cycle - first): ``cyc_end[c]`` the trace index after its last input frame,
    ``cyc_faults[c]``, ``cyc_status[c]`` the FL status, ``cyc_cap[c]`` est_out[:, cap_cols]; the output frames
    of the sending cycles into ``out_rows``/``out_t`` (their count is returned with the state to resume from).
    Returns (next frame index, next cycle, output frames written)."""
    rows, t_rx, af, ai = borrowed(rows), borrowed(t_rx), borrowed(af), borrowed(ai)  # held by the caller
    views = _views(af, ai)
    est_out, o_values, o_frames = views[V_EST_OUT], views[V_O_VALUES], views[V_O_FRAMES]
    width = o_frames.shape[1]
    n_o = 0
    c = 0
    while k < k_stop:
        t_k = t0 + (k + 1) * period
        j = i
        while j < n and t_rx[j] <= t_k:
            j += 1
        with_health = (k % health_every) == 0
        send = (k % output_divisor) == 0
        if with_health:
            o_values[uptime_slot] = (t_k - t0) * 1e-9
            o_values[state_slot] = SVC_RUNNING
        n_out = N_FRICTION_MSGS + (1 if with_health else 0)
        faults = _cycle(rows[i:j], t_rx[i:j], j - i, t_k, views, n_out, False)
        if send:
            for q in range(n_out):
                for b in range(width):  # byte by byte: a row assignment costs ~50 ns (a view and a broadcast)
                    out_rows[n_o, b] = o_frames[q, b]
                out_t[n_o] = t_k
                n_o += 1
        cyc_end[c] = j
        cyc_faults[c] = faults
        st = est_out[0, O_STATUS]
        cyc_status[c] = np.int64(st) if st == st else ST_INVALID
        for q in range(cap_cols.shape[0]):
            for w in range(est_out.shape[0]):
                cyc_cap[c, w, q] = est_out[w, cap_cols[q]]
        c += 1
        i = j
        k += 1
        if i >= n:
            break
    return i, k, n_o


class Cycle:
    """Every array of the cycle, allocated once and then moved into one arena (runtime/arena.py): the
    attributes below are views of it, so Python (service, replay, tests) reads what the kernels write."""

    def __init__(self, profile, vehicle, cycle_hz: int = 1000, overrides=None, step_on: str = "auto",
                 tire: TireSourceConfig | None = None):
        self.profile = profile
        self.vehicle = vehicle
        self.cycle_hz = cycle_hz
        self.layout = profile.layout()
        slot_msg = np.zeros(N_INPUTS, np.int64)
        slot_messages(self.layout.sig_i, N_INPUTS, slot_msg)
        self.slot_msg = slot_msg
        trigger = self._trigger(step_on)
        est = Estimator(vehicle, timeout_ns=profile.slot_timeout_ns(), cycle_hz=cycle_hz, overrides=overrides,
                        still_timeout_ns=profile.slot_still_timeout_ns(), steer_relative=profile.steer_relative)
        self.olayout, omap, self.health_slots = output_layout()
        # the in-tire source (its frames on the same drain); without one, placeholders of the right types
        self.tire_on = tire is not None
        self.tire = TireSource(tire, mu_max=float(est.params.p[P_MU_MAX])) if tire is not None else NoTireSource()
        t_sig_i, t_sig_f, t_msg_i, tf, ti = self.tire.arrays()
        self.arena = A.build({
            "u": np.full(N_INPUTS, np.nan), "pf": est.params.f, "sf": est.state.f, "est_out": est.out,
            "diag": est.diag, "sig_f": self.layout.sig_f, "o_sig_f": self.olayout.sig_f,
            "o_values": np.zeros(max(self.olayout.n_slots, 1)), "t_sig_f": t_sig_f, "tf": tf,
            "u_t_ns": np.zeros(N_INPUTS, np.int64), "pi": est.params.i, "si": est.state.i,
            "cstate": codec.new_codec_state(self.layout.msg_i.shape[0]), "slot_msg": slot_msg,
            "sig_i": self.layout.sig_i, "msg_i": self.layout.msg_i, "o_sig_i": self.olayout.sig_i,
            "o_msg_i": self.olayout.msg_i, "o_cstate": codec.new_codec_state(self.olayout.msg_i.shape[0]),
            "omap": omap, "o_frames": np.zeros((len(OUTPUT_MESSAGES), FRAME_BYTES), np.uint8),
            "t_sig_i": t_sig_i, "t_msg_i": t_msg_i, "ti": ti})
        v = self.arena.view
        est.rehome(v("pf"), v("pi"), v("sf"), v("si"), v("est_out"), v("diag"))
        self.tire.rehome(v("tf"), v("ti"))
        self.est = est
        self.u, self.u_t_ns, self.cstate, self.slot_msg = v("u"), v("u_t_ns"), v("cstate"), v("slot_msg")
        self.o_values, self.o_cstate, self.o_frames, self.omap = v("o_values"), v("o_cstate"), v("o_frames"), v("omap")
        self._af, self._ai = self.arena.af, self.arena.ai
        self._ai[A.C_TRIG] = trigger
        self._ai[A.C_TIRE_ON] = 1 if self.tire_on else 0
        self._n_out = self._invalid = -1  # the controls as last written (-1: not yet)
        self._fast: MmsgIO | None = None  # the link I/O buffer run_io last checked
        major, minor, patch = (int(x) for x in (__version__.split(".") + ["0", "0"])[:3])
        self.set_health(SwVersionMajor=major, SwVersionMinor=minor, SwVersionPatch=patch)  # offline too
        self.faults = 0

    @property
    def trigger(self) -> int:
        return int(self._ai[A.C_TRIG])

    def run(self, frames, t_rx, n, t_ns, with_health=False, invalid=False) -> int:
        """One cycle; the output frames are ``self.o_frames[:self.n_out(with_health)]``."""
        self._controls(with_health, invalid)
        self.faults = cycle_run(frames, t_rx, n, t_ns, self._af, self._ai)
        return self.faults

    def _controls(self, with_health: bool, invalid: bool):
        """The arena's controls for this cycle, written only when they change (rarely)."""
        n_out = N_FRICTION_MSGS + 1 if with_health else N_FRICTION_MSGS
        if n_out != self._n_out:
            self._ai[A.C_N_OUT] = self._n_out = n_out
        if int(invalid) != self._invalid:
            self._ai[A.C_INVALID] = self._invalid = int(invalid)

    def run_io(self, fast: MmsgIO, t_ns, with_health=False, n_send=0) -> int:
        """One cycle with the raw link's receive and send in the same call (``cycle_io_run``): frames drained
        into the link's buffer (their count: ``fast.io[IO_N]``), ``n_send`` output frames sent."""
        self._controls(with_health, False)
        if fast is not self._fast:  # once per link buffer: its headers must point at this cycle's rows
            if not same_buffer(fast.tx_rows, self.o_frames):
                raise ValueError("run_io: the link's I/O buffer sends other rows than this cycle's output frames")
            self._fast = fast
        io = fast.io
        io[IO_N_SEND] = n_send
        self.faults = cycle_io_run(fast.rx_rows, fast.rx_t, io, t_ns, self._af, self._ai)
        return self.faults

    def run_block(self, rows, t_rx, n, i, k, t0, k_stop, health_every, output_divisor, cap_cols, out_rows, out_t,
                  cyc_end, cyc_faults, cyc_status, cyc_cap) -> tuple:
        """Cycles ``k`` .. ``k_stop - 1`` of an offline replay in one njit call (``cycle_block``)."""
        if out_rows.shape[1] != self.o_frames.shape[1]:  # cycle_block copies rows byte by byte, unchecked
            raise ConfigError(f"output rows of {out_rows.shape[1]} bytes, the cycle's frames have "
                              f"{self.o_frames.shape[1]}")
        period = 1_000_000_000 // self.cycle_hz
        i, k, n_o = cycle_block(rows, t_rx, n, i, k, np.int64(t0), np.int64(period), k_stop, health_every,
                                output_divisor, self.health_slots["Uptime"], self.health_slots["ServiceState"],
                                self._af, self._ai, cap_cols, out_rows, out_t, cyc_end, cyc_faults, cyc_status,
                                cyc_cap)
        return int(i), int(k), int(n_o)

    def _trigger(self, step_on: str) -> int:
        """The sample mode's message row (see cycle_run), or -1 for the timer mode. ``auto``: sample
        mode when the IMU's message comes at the cycle rate (a 100 Hz IMU is held, the estimator's
        filters are designed for the cycle rate)."""
        if step_on not in STEP_ON:
            raise ConfigError(f"step_on must be one of {', '.join(STEP_ON)}, got {step_on!r}")
        m = int(self.slot_msg[IN_AX])
        if step_on == "timer" or m < 0:
            return -1
        return m if self.layout.msg_i[m, M_PERIOD_NS] * self.cycle_hz == 1_000_000_000 else -1

    @staticmethod
    def n_out(with_health: bool) -> int:
        return N_FRICTION_MSGS + (1 if with_health else 0)

    def set_health(self, **values):
        for k, v in values.items():
            self.o_values[self.health_slots[k]] = v

    def warmup(self):
        """Compile (or load) the cycle on throw-away copies, then restore a fresh state."""
        frames = np.zeros((1, FRAME_BYTES), np.uint8)
        t = np.zeros(1, np.int64)
        saved = (self._af.copy(), self._ai.copy())
        self.run(frames, t, 0, 0, with_health=True)
        # the raw link's variant too, on a closed descriptor (counts it down in the throw-away buffer only)
        if not UNSUPPORTED:
            fast = MmsgIO(-1, frames, t, np.zeros_like(self.o_frames))
            cycle_io_run(frames, t, fast.io, 0, self._af, self._ai)
        self._af[:], self._ai[:] = saved
        self._n_out = self._invalid = -1

    def input_ids(self) -> list:
        return self.profile.frame_ids

