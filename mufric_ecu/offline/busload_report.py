"""Bus-load report for a DBC at the rates the service actually uses (``mufric-ecu busload``)."""

from ..canio.busload import LoadRow, bus_load, frame_time_s
from ..config.rates import RATES

LOAD_LIMIT = 0.60  # the native set's budget at 1 kHz (issue: "at or below 60 %")
ECU_NODE = "MUFRIC_ECU"
HEALTH_MESSAGE = "MUFRIC_HEALTH"


def bitrates(db, arb=None, data=None):
    attrs = db.dbc.attributes if db.dbc is not None else {}
    a = arb or (attrs["Baudrate"].value if "Baudrate" in attrs else RATES.arb_bitrate)
    d = data or (attrs["BaudRateCANFD"].value if "BaudRateCANFD" in attrs else RATES.data_bitrate)
    return int(a), int(d)


def message_rate(msg, output_hz: float, input_hz: float, health_hz: float):
    """Rate the service sends or expects a message at; None where the DBC gives none."""
    if ECU_NODE in msg.senders:
        return health_hz if msg.name == HEALTH_MESSAGE else output_hz
    if msg.dbc is not None and "MufricE2EProfile" in msg.dbc.attributes:
        return input_hz
    if msg.cycle_time:
        return 1000.0 / msg.cycle_time
    return None


def load_rows(db, arb_bps, data_bps, output_hz, input_hz=RATES.input_hz, health_hz=RATES.health_hz):
    rows, skipped = [], []
    for msg in db.messages:
        rate = message_rate(msg, output_hz, input_hz, health_hz)
        if rate is None:
            skipped.append(msg.name)
            continue
        t = frame_time_s(msg.length, msg.is_fd, arb_bps, data_bps, msg.is_extended_frame)
        rows.append(LoadRow(msg.name, msg.frame_id, msg.length, msg.is_fd, rate, t * 1e6))
    return rows, skipped


def report(db, dbc_name, arb=None, data=None, output_divisor=RATES.output_divisor):
    arb_bps, data_bps = bitrates(db, arb, data)
    scenarios = {}
    for key, out_hz in (("as_sent", RATES.cycle_hz / output_divisor), ("outputs_100hz", 100.0)):
        rows, skipped = load_rows(db, arb_bps, data_bps, out_hz)
        load = bus_load(rows)
        scenarios[key] = {
            "output_hz": out_hz,
            "load": load,
            "within_limit": load <= LOAD_LIMIT,
            "messages": [{"name": r.name, "id": f"0x{r.frame_id:X}", "bytes": r.n_bytes, "fd": r.fd,
                          "rate_hz": r.rate_hz, "frame_us_worst": r.frame_us, "load": r.load} for r in rows],
            "skipped_no_rate": skipped,
        }
    return {"dbc": dbc_name, "arb_bitrate": arb_bps, "data_bitrate": data_bps, "limit": LOAD_LIMIT,
            "scenarios": scenarios}
