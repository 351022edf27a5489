"""Codec benchmark: one cycle's native input drain decoded, one cycle's outputs encoded,
the njit codec (one call from Python each) next to cantools on the same frames, same run."""

import time
from typing import Any

import numpy as np
from cantools.autosar.end_to_end import apply_profile5_crc, check_profile5_crc

from ..canio.frames import FRAME_BYTES, FrameBuffer, frame_fields
from ..config.profile import load_profile
from ..dbc import codec
from ..dbc.database import native_dbc
from ..dbc.layout import e2e_of, whole_messages_layout

OUTPUT_MESSAGES = ("MUFRIC_MU_WHEEL", "MUFRIC_MU_ROAD")


def _stats_us(samples_ns) -> dict:
    a = np.asarray(samples_ns, dtype=np.float64) / 1e3
    return {"p50": float(np.median(a)), "p99": float(np.percentile(a, 99)), "max": float(a.max()), "n": int(a.size)}


def _time(fn, n):
    out = np.empty(n, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(n):
        t0 = clock()
        fn()
        out[i] = clock() - t0
    return out


def input_cycles(n_cycles=256, seed=0):
    """``n_cycles`` consecutive cycles of the native 1 kHz input frames (MUFRIC_IN, MUFRIC_TORQUE),
    validly encoded with running counters, as one frame buffer per cycle."""
    rng = np.random.default_rng(seed)
    profile = load_profile("native")
    lay = profile.layout(encode=True)
    k = lay.msg_i.shape[0]
    cst = codec.new_codec_state(k)
    cycles = []
    for c in range(n_cycles):
        values = rng.normal(0, 1, lay.n_slots)
        buf = FrameBuffer(k)
        for m in range(k):
            codec.encode_message(m, values, lay.sig_i, lay.sig_f, lay.msg_i, buf.rows, m, cst)
            buf.t_ns[m] = c * 1_000_000
        buf.n = k
        cycles.append(buf)
    return profile, cycles


def run(n: int = 20000, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    profile, cycles = input_cycles(256, seed)
    lay = profile.layout()
    values = np.zeros(lay.n_slots)
    cstate = codec.new_codec_state(lay.msg_i.shape[0])
    sig_i, sig_f, msg_i = lay.sig_i, lay.sig_f, lay.msg_i
    k = cycles[0].n
    it = [0]

    def ours_decode():
        buf = cycles[it[0] & 255]
        it[0] += 1
        codec.decode_frames(buf.rows, buf.t_ns, k, sig_i, sig_f, msg_i, values, cstate)

    db = native_dbc()
    frames = [frame_fields(cycles[0].rows[i]) for i in range(k)]
    by_id = {m.frame_id: m for m in db.messages}

    def cantools_decode():
        for ident, data, *_ in frames:
            db.decode_message(ident, data, decode_choices=False)

    def cantools_decode_e2e():
        for ident, data, *_ in frames:
            msg = by_id[ident]
            check_profile5_crc(data, e2e_of(msg)[1])
            db.decode_message(ident, data, decode_choices=False)

    out_msgs = [db.get_message_by_name(n_) for n_ in OUTPUT_MESSAGES]
    olay = whole_messages_layout(out_msgs)
    ovalues = rng.uniform(0, 1, olay.n_slots)
    ocstate = codec.new_codec_state(len(out_msgs))
    oframes = np.zeros((len(out_msgs), FRAME_BYTES), np.uint8)

    def ours_encode():
        codec.encode_frames(0, len(out_msgs), ovalues, olay.sig_i, olay.sig_f, olay.msg_i, oframes, ocstate)

    phys = []
    for msg in out_msgs:
        d = {}
        for s in msg.signals:
            d[s.name] = 0 if s.name in ("CRC", "Counter") else float(ovalues[olay.slot_of[f"{msg.name}.{s.name}"]])
            if s.choices is not None or s.length <= 2:
                d[s.name] = 1
        phys.append((msg, d, e2e_of(msg)[1]))

    def cantools_encode():
        for msg, d, _ in phys:
            db.encode_message(msg.frame_id, d, strict=False)

    def cantools_encode_e2e():
        for msg, d, did in phys:
            apply_profile5_crc(db.encode_message(msg.frame_id, d, strict=False), did)

    for f in (ours_decode, cantools_decode, ours_encode, cantools_encode):
        f()  # warm-up (JIT compile, caches)
    rejected_before = int(cstate[:-1, codec.MS_REJECTED].sum())
    res: dict[str, Any] = {}
    # interleave in blocks so that machine noise hits every variant alike
    names = {"decode_ours": ours_decode, "decode_cantools": cantools_decode,
             "decode_cantools_e2e": cantools_decode_e2e, "encode_ours": ours_encode,
             "encode_cantools": cantools_encode, "encode_cantools_e2e": cantools_encode_e2e}
    samples: dict[str, list[np.ndarray]] = {kk: [] for kk in names}
    block = max(n // 20, 1)
    for _ in range(20):
        for kk, f in names.items():
            samples[kk].append(_time(f, block))
    for kk in names:
        res[kk] = _stats_us(np.concatenate(samples[kk]))
    res["rejected_frames"] = int(cstate[:-1, codec.MS_REJECTED].sum()) - rejected_before  # must stay 0
    res["frames_per_cycle"] = {"decode": k, "encode": len(out_msgs)}
    res["ratio_decode"] = res["decode_cantools"]["p50"] / res["decode_ours"]["p50"]
    res["ratio_decode_e2e"] = res["decode_cantools_e2e"]["p50"] / res["decode_ours"]["p50"]
    res["ratio_encode"] = res["encode_cantools"]["p50"] / res["encode_ours"]["p50"]
    res["ratio_encode_e2e"] = res["encode_cantools_e2e"]["p50"] / res["encode_ours"]["p50"]
    return res
