"""A short native-profile trace (synthetic braking, E2E-protected frames) shared by runtime tests."""

import numpy as np
import pytest

from mufric_ecu.canio.candump import CandumpWriter
from mufric_ecu.canio.frames import FRAME_BYTES
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.dbc import codec
from mufric_ecu.tools.synthetic import drive


def write_native_trace(path, seconds=1.5, decel=6.0, seed=0):
    v = load_vehicle()
    p = load_profile("native", v)
    lay = p.layout(encode=True)
    cst = codec.new_codec_state(lay.msg_i.shape[0])
    frame = np.zeros((1, FRAME_BYTES), np.uint8)
    vals = np.full(lay.n_slots, np.nan)
    n = int(seconds * 1000)
    with CandumpWriter(path, "vcan0") as w:
        for k, (t, u, ut) in enumerate(drive(v, n, lambda k: -decel if k > n // 3 else 0.0,
                                             slip_fn=lambda k: -0.08 if k > n // 3 else 0.0, noise=0.01, seed=seed)):
            vals[:16] = u
            codec.encode_message(0, vals, lay.sig_i, lay.sig_f, lay.msg_i, frame, 0, cst)  # MUFRIC_IN only
            w.write_row(t, frame[0])
    return path


@pytest.fixture(scope="session")
def native_trace(tmp_path_factory):
    return write_native_trace(tmp_path_factory.mktemp("traces") / "braking_native.log")
