"""``mufric-ecu busload``: worst-case bus load of a DBC's messages at the service's rates."""


from ..dbc.database import load_dbc
from ..offline.busload_report import report
from .common import write_json


def add_parser(sub):
    p = sub.add_parser(
        "busload", help="worst-case bus load (bit stuffing included) at the configured bitrates",
        description="Worst-case bus load of every message of a DBC, bit stuffing included. For the product's own "
                    "DBC, inputs count at 1 kHz, friction outputs at the service's output rate (every cycle "
                    "unless --output-divisor says otherwise) and health at 10 Hz; other DBCs use their "
                    "GenMsgCycleTime. The report shows the load as sent and with outputs at 100 Hz.")
    p.add_argument("dbc", nargs="?", default="mufric.dbc", help="DBC file or packaged name (default: mufric.dbc)")
    p.add_argument("--arb-bitrate", type=int, help="nominal bitrate, bit/s (default: the DBC's, else 500000)")
    p.add_argument("--data-bitrate", type=int, help="CAN FD data bitrate, bit/s (default: the DBC's, else 5000000)")
    p.add_argument("--output-divisor", type=int, default=1, help="friction frames every Nth 1 kHz cycle (default 1)")
    p.add_argument("--json", metavar="PATH", help="also write the report as JSON ('-' for stdout)")
    p.set_defaults(run=run)


def run(args):
    db = load_dbc(args.dbc, strict=False)
    rep = report(db, str(args.dbc), args.arb_bitrate, args.data_bitrate, args.output_divisor)
    if args.json != "-":
        print(f"{rep['dbc']}: arbitration {rep['arb_bitrate'] / 1e3:g} kbit/s, data {rep['data_bitrate'] / 1e6:g} "
              f"Mbit/s, worst case with bit stuffing")
        for key, title in (("as_sent", "as the service sends it"), ("outputs_100hz", "with outputs at 100 Hz")):
            sc = rep["scenarios"][key]
            print(f"\n{title} (outputs at {sc['output_hz']:g} Hz):")
            print(f"  {'message':<24}{'id':>7}{'bytes':>6}{'FD':>4}{'rate Hz':>9}{'frame us':>10}{'load %':>8}")
            for m in sc["messages"]:
                print(f"  {m['name']:<24}{m['id']:>7}{m['bytes']:>6}{'y' if m['fd'] else 'n':>4}{m['rate_hz']:>9g}"
                      f"{m['frame_us_worst']:>10.1f}{100 * m['load']:>8.2f}")
            verdict = "within" if sc["within_limit"] else "OVER"
            print(f"  total {100 * sc['load']:.1f} % ({verdict} the {100 * rep['limit']:.0f} % budget)")
            if sc["skipped_no_rate"]:
                print(f"  {len(sc['skipped_no_rate'])} messages without a cycle time not counted")
    if args.json:
        write_json(args.json, rep)
    return 0
