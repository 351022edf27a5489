"""The in-tire accelerometer source in the service (Hong et al.; kernels/intire.py): frames of
dbc/mufric_tire.dbc in, per-wheel friction into the fusion (kernels/fusion.py fusion_tire).

``TireSource`` allocates everything once: the tire DBC's codec tables and state, per wheel the
revolution being assembled and the last complete one, the kernel's ring buffers and outputs.
Inside the cycle's one njit call (runtime/cycle.py): ``tire_frame`` files each tire frame's block
into its wheel's revolution (intire_assemble: a gap, a step back or a failed frame discards the
revolution); ``tire_update`` then runs at most one complete revolution through intire_revolution
(round robin over the wheels, so a cycle pays for one: 5-15 us, bench --sections intire) with the
wheel's normal force from the vehicle-sensor estimator, and fuses every wheel whose in-tire estimate
is fresh into the estimator's outputs.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..dbc import codec
from ..dbc.database import load_dbc
from ..dbc.layout import M_ID, whole_messages_layout
from ..errors import ConfigError
from ..jit import njit
from ..kernels.brush import brush_mu_from_share
from ..kernels.fusion import fusion_tire
from ..kernels.intire import (
    AS_OUT_LEN,
    AS_READY,
    IO_STATUS,
    IO_X,
    IT_OK,
    MAXP,
    MODE_PAPER,
    MODE_PROFILE,
    N_AS,
    N_IO,
    N_MOM,
    intire_assemble,
    intire_revolution,
)
from .layout import O_FZ, O_HI, O_LO, O_MU, O_ROAD_SPLIT, O_STATUS, O_UX, O_UY, ROAD
from .step import outputs_sanitize, road_fuse

TIRE_DBC = "mufric_tire.dbc"
WHEEL_MESSAGES = ("TIRE_ACC_FL", "TIRE_ACC_FR", "TIRE_ACC_RL", "TIRE_ACC_RR")
N_BLOCK = 14  # samples per frame and axis (dbc/mufric_tire.dbc)
REV_CAP = 16384  # samples of the longest revolution kept: 14 kHz x 2 pi x 0.344 m / 16384 = 1.85 m/s (6.7 km/h)
# tmap columns: the wheel message's slots
TM_WHEEL, TM_REV_START, TM_SEQ, TM_R0 = 0, 1, 2, 3
TM_Y0 = TM_R0 + N_BLOCK
N_TM = TM_Y0 + N_BLOCK
# tp (float64 parameters)
(TP_FS, TP_R0, TP_CBEND, TP_ETA, TP_MODE, TP_NFIT, TP_UMIN, TP_XMIN, TP_TOL, TP_MAX_AGE, TP_MU_MAX,
 TP_VALID_AGE) = range(12)
N_TP = 12
# ts (int64 state): per wheel pending flag, last OK time; then the round-robin pointer and counters
TS_NEXT, TS_REVS, TS_OK, TS_DISCARDED = 8, 9, 10, 11
N_TS = 12
# tire_update's per-wheel use of the source (kernels/fusion.py TF_*), for the eval and the health report
N_TU = 4
# The state lives in two flat buffers (tf float64, ti int64) so that the cycle takes two arguments for it,
# not sixteen (each array argument costs ~70 ns to unbox per call); ti's header gives the sizes and offsets.
(H_NSLOTS, H_NFIT, H_NCS, H_VALUES, H_TP, H_ASM, H_CUR, H_REV, H_BLK, H_BUFY, H_BUFG, H_MOM, H_BLEN, H_RING, H_OUT,
 H_MUT, H_CSTATE, H_TMAP, H_TS, H_USE) = range(20)
N_H = 20


@dataclass(frozen=True)
class TireSourceConfig:
    """The kernel's nominal parameters: offline/intire_eval.py measures what they give on the simulator's
    sensor (whose carcass is not the kernel's)."""

    fs_hz: float = 14000.0  # dbc/mufric_tire.dbc
    r0_m: float = 0.344
    c_bend: float = 6000.0
    eta: float = 0.25  # the paper mode's trail factor (17)-(18)
    mode: int = MODE_PROFILE
    n_fit: int = 5
    u_min: float = 0.05
    x_min: float = 0.3
    tol: float = 0.15  # the bounds the source claims: intire_eval's steady-slip errors were <= 0.12 where it answers
    max_age_s: float = 0.5  # a revolution takes 0.1 s at 80 km/h, 0.4 s at 20 km/h
    valid_age_s: float = 0.25  # the source alone makes a wheel VALID only this fresh (kernels/fusion.py)

    def __post_init__(self):
        if self.mode not in (MODE_PAPER, MODE_PROFILE):
            raise ConfigError(f"tire source: mode must be {MODE_PAPER} (paper) or {MODE_PROFILE} (profile)")
        if not (self.fs_hz > 0 and self.r0_m > 0 and self.c_bend > 0 and 1 <= self.n_fit <= 50 and self.tol > 0
                and self.max_age_s > 0 and 0 <= self.valid_age_s <= self.max_age_s):
            raise ConfigError(f"tire source: parameter out of range in {self}")


def tire_layout():
    """Codec tables of the four modules' messages (every signal, E2E and counter from the DBC)."""
    db = load_dbc(TIRE_DBC)
    return whole_messages_layout([db.get_message_by_name(n) for n in WHEEL_MESSAGES], protect=True)


def tire_slot_map(layout) -> np.ndarray:
    """tmap[wheel, TM_*]: the slot of each signal of the wheel's message."""
    tmap = np.zeros((4, N_TM), np.int64)
    so = layout.slot_of
    for w, name in enumerate(WHEEL_MESSAGES):
        tmap[w, TM_WHEEL] = so[f"{name}.WheelId"]
        tmap[w, TM_REV_START] = so[f"{name}.RevStart"]
        tmap[w, TM_SEQ] = so[f"{name}.BlockSeq"]
        for i in range(N_BLOCK):
            tmap[w, TM_R0 + i] = so[f"{name}.AccRadial{i:02d}"]
            tmap[w, TM_Y0 + i] = so[f"{name}.AccLateral{i:02d}"]
    return tmap


class TireSource:
    def __init__(self, cfg: TireSourceConfig = TireSourceConfig(), mu_max: float = 1.3):
        self.cfg = cfg
        self.layout = tire_layout()
        self.ids = [int(r) for r in self.layout.msg_i[:, M_ID]]
        nf, ns = cfg.n_fit, self.layout.n_slots
        cs = codec.new_codec_state(len(WHEEL_MESSAGES))
        f_parts = [(H_VALUES, (ns,)), (H_TP, (N_TP,)), (H_ASM, (4, N_AS)), (H_CUR, (4, 2, REV_CAP)),
                   (H_REV, (4, 2, REV_CAP)), (H_BLK, (2, N_BLOCK)), (H_BUFY, (4, nf, MAXP)), (H_BUFG, (4, nf, MAXP)),
                   (H_MOM, (4, nf, N_MOM)), (H_BLEN, (4, nf)), (H_RING, (4, 2)), (H_OUT, (4, N_IO)),
                   (H_MUT, (4,))]
        i_parts = [(H_CSTATE, cs.shape), (H_TMAP, (4, N_TM)), (H_TS, (N_TS,)), (H_USE, (N_TU,))]
        self._parts = (f_parts, i_parts)
        tf = np.zeros(sum(int(np.prod(sh)) for _, sh in f_parts))
        ti = np.zeros(N_H + sum(int(np.prod(sh)) for _, sh in i_parts), np.int64)
        ti[H_NSLOTS], ti[H_NFIT], ti[H_NCS] = ns, nf, cs.shape[1]
        for parts, o in ((f_parts, 0), (i_parts, N_H)):
            for h, sh in parts:
                ti[h] = o
                o += int(np.prod(sh))
        self._bind(tf, ti)
        self.values[:] = np.nan
        self.out[:] = np.nan
        self.mu_t[:] = np.nan
        self.cstate[:] = cs
        self.tmap[:] = tire_slot_map(self.layout)
        self.tp[[TP_FS, TP_R0, TP_CBEND, TP_ETA, TP_MODE, TP_NFIT, TP_UMIN, TP_XMIN, TP_TOL, TP_MAX_AGE, TP_MU_MAX,
                 TP_VALID_AGE]] = (cfg.fs_hz, cfg.r0_m, cfg.c_bend, cfg.eta, cfg.mode, cfg.n_fit, cfg.u_min,
                                   cfg.x_min, cfg.tol, cfg.max_age_s, mu_max, cfg.valid_age_s)
        self.ts[4:8] = codec.NEVER

    def _bind(self, tf, ti):
        """The named arrays as views of the flat buffers ``tf``, ``ti`` (offsets in ti's header)."""
        self.tf, self.ti = tf, ti
        views = {}
        f_parts, i_parts = self._parts
        for buf, parts in ((tf, f_parts), (ti, i_parts)):
            for h, sh in parts:
                o = int(ti[h])
                views[h] = buf[o:o + int(np.prod(sh))].reshape(sh)
        self.values, self.tp, self.asm, self.cur, self.rev, self.blk = (views[h] for h in (H_VALUES, H_TP, H_ASM, H_CUR,
                                                                                         H_REV, H_BLK))
        self.buf_y, self.buf_g, self.buf_mom, self.buf_len, self.ring, self.out, self.mu_t = (
            views[h] for h in (H_BUFY, H_BUFG, H_MOM, H_BLEN, H_RING, H_OUT, H_MUT))
        self.cstate, self.tmap, self.ts, self.use = (views[h] for h in (H_CSTATE, H_TMAP, H_TS, H_USE))

    def rehome(self, tf, ti):
        """Move the source's buffers into ``tf``, ``ti`` (the cycle's arena), which must have their shapes."""
        if tf.shape != self.tf.shape or ti.shape != self.ti.shape:
            raise ValueError("tire source buffers cannot move to buffers of other shapes")
        tf[:] = self.tf
        ti[:] = self.ti
        self._bind(tf, ti)

    def arrays(self):
        """The arrays the cycle takes for the source, in its order."""
        L = self.layout
        return L.sig_i, L.sig_f, L.msg_i, self.tf, self.ti


@njit
def tire_views(tf, ti):
    """The source's arrays as views of its two flat buffers (TireSource's layout)."""
    ns, nf, ncs = ti[H_NSLOTS], ti[H_NFIT], ti[H_NCS]
    values = tf[ti[H_VALUES]:ti[H_VALUES] + ns]
    tp = tf[ti[H_TP]:ti[H_TP] + N_TP]
    asm = tf[ti[H_ASM]:ti[H_ASM] + 4 * N_AS].reshape((4, N_AS))
    cur = tf[ti[H_CUR]:ti[H_CUR] + 8 * REV_CAP].reshape((4, 2, REV_CAP))
    rev = tf[ti[H_REV]:ti[H_REV] + 8 * REV_CAP].reshape((4, 2, REV_CAP))
    blk = tf[ti[H_BLK]:ti[H_BLK] + 2 * N_BLOCK].reshape((2, N_BLOCK))
    buf_y = tf[ti[H_BUFY]:ti[H_BUFY] + 4 * nf * MAXP].reshape((4, nf, MAXP))
    buf_g = tf[ti[H_BUFG]:ti[H_BUFG] + 4 * nf * MAXP].reshape((4, nf, MAXP))
    buf_mom = tf[ti[H_MOM]:ti[H_MOM] + 4 * nf * N_MOM].reshape((4, nf, N_MOM))
    buf_len = tf[ti[H_BLEN]:ti[H_BLEN] + 4 * nf].reshape((4, nf))
    ring = tf[ti[H_RING]:ti[H_RING] + 8].reshape((4, 2))
    out = tf[ti[H_OUT]:ti[H_OUT] + 4 * N_IO].reshape((4, N_IO))
    mu_t = tf[ti[H_MUT]:ti[H_MUT] + 4]
    cstate = ti[ti[H_CSTATE]:ti[H_CSTATE] + 5 * ncs].reshape((5, ncs))
    tmap = ti[ti[H_TMAP]:ti[H_TMAP] + 4 * N_TM].reshape((4, N_TM))
    ts = ti[ti[H_TS]:ti[H_TS] + N_TS]
    use = ti[ti[H_USE]:ti[H_USE] + N_TU]
    return values, cstate, tmap, tp, asm, cur, rev, blk, buf_y, buf_g, buf_mom, buf_len, ring, out, mu_t, ts, use


class NoTireSource:
    """Stands in for a TireSource where the service has none: arrays of the same types (never read), so
    that the cycle compiles once for both."""

    ids = ()

    def arrays(self):
        return np.zeros((1, 1), np.int64), np.zeros((1, 1)), np.zeros((1, 1), np.int64), np.zeros(1), \
            np.zeros(N_H, np.int64)

    def rehome(self, tf, ti):
        """Nothing to move: the placeholders are never read."""


@njit
def tire_frame(buf, base, t_ns, sig_i, sig_f, msg_i, values, cstate, tmap, asm, cur, rev, blk, ts):
    """The frame at ``buf[base:]`` if it is a tire module's: decoded, its block filed into its wheel's
    revolution. Returns True when the frame was a tire frame (accepted or not)."""
    m = codec.frame_message(codec.frame_id_word(buf, base), msg_i)
    if m < 0:
        return False
    w = codec.decode_frame(buf, base, t_ns, sig_i, sig_f, msg_i, values, cstate)
    ok = w >= 0 and values[tmap[m, TM_WHEEL]] == m  # the module's wheel ID agrees with its message
    for i in range(N_BLOCK):
        blk[0, i] = values[tmap[m, TM_R0 + i]] if ok else np.nan
        blk[1, i] = values[tmap[m, TM_Y0 + i]] if ok else np.nan
    seq = values[tmap[m, TM_SEQ]]
    rs = values[tmap[m, TM_REV_START]]
    if not (seq >= 0.0 and seq < 65536.0):
        seq = 0.0
        ok = False
    st = intire_assemble(int(seq), ok and rs == 1.0, ok, blk[0], blk[1], N_BLOCK, asm[m], cur[m, 0], cur[m, 1],
                         rev[m, 0], rev[m, 1])
    if st == AS_READY:
        ts[m] = 1
    elif st != 0:
        ts[TS_DISCARDED] += 1
    return True


@njit
def tire_update(t_ns, est_out, tp, asm, rev, buf_y, buf_g, buf_mom, buf_len, ring, out, mu_t, ts, use):
    """At most one pending revolution through the kernel, then every wheel's fusion (fusion_tire) into
    ``est_out`` rows 0-3 and the road row again; ``use[w]``: what the source did for wheel w (TF_*)."""
    for k in range(4):
        w = (ts[TS_NEXT] + k) % 4
        if ts[w] == 0:
            continue
        ts[w] = 0
        ts[TS_NEXT] = (w + 1) % 4
        ts[TS_REVS] += 1
        fz = est_out[w, O_FZ]
        n = int(asm[w, AS_OUT_LEN])
        st = intire_revolution(rev[w, 0], rev[w, 1], n, tp[TP_FS], fz, tp[TP_R0], tp[TP_CBEND], tp[TP_ETA],
                               int(tp[TP_MODE]), int(tp[TP_NFIT]), tp[TP_UMIN], tp[TP_XMIN], buf_y[w], buf_g[w],
                               buf_mom[w], buf_len[w], ring[w], out[w])
        if st == IT_OK:
            ts[4 + w] = t_ns
            ts[TS_OK] += 1
        break
    for w in range(4):
        age_s = (t_ns - ts[4 + w]) * 1e-9 if ts[4 + w] != codec.NEVER else np.inf
        # the source's friction: its sliding share x (from the trail ratio) with the utilisation the vehicle
        # sensors measure now (the in-tire F_y scale depends on the carcass and the load; the 6-DoF RLS
        # utilisation does not), by the brush model
        x = out[w, IO_X] if out[w, IO_STATUS] == IT_OK else np.nan
        if est_out[ROAD, O_ROAD_SPLIT] == 1.0:
            x = np.nan  # a split guard withdrew an estimate: the wheels' utilisation is their axle's, not their own
        mu_t[w] = brush_mu_from_share(math.hypot(est_out[w, O_UX], est_out[w, O_UY]), x)
        mu, lo, hi, st, u = fusion_tire(est_out[w, O_MU], est_out[w, O_LO], est_out[w, O_HI], est_out[w, O_STATUS],
                                        mu_t[w], age_s, tp[TP_MAX_AGE], tp[TP_VALID_AGE], tp[TP_TOL], tp[TP_MU_MAX])
        est_out[w, O_MU] = mu
        est_out[w, O_LO] = lo
        est_out[w, O_HI] = hi
        est_out[w, O_STATUS] = st
        use[w] = u
    road_fuse(est_out, tp[TP_MU_MAX])
    outputs_sanitize(est_out, tp[TP_MU_MAX])
