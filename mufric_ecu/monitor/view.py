"""The monitor's screen: a rich live table where rich is installed and the output is a terminal, else one
plain line per refresh (CI logs, pipes)."""

import math

from .model import WHEELS, Snapshot

MU_SCALE = 1.3  # the gauges' full scale (the estimator's mu_max)
GAUGE = 32


def _f(x, fmt="{:.2f}"):
    return fmt.format(x) if x == x and math.isfinite(x) else "n/a"


def gauge(est: float, lo: float, hi: float, width: int = GAUGE) -> str:
    """[lo, hi] as a bar on 0..MU_SCALE, the estimate as a mark: '···███|██···'."""
    def pos(x):
        return min(max(int(round(x / MU_SCALE * (width - 1))), 0), width - 1)
    cells = ["·"] * width
    if lo == lo and hi == hi:
        for i in range(pos(lo), pos(hi) + 1):
            cells[i] = "█"
    if est == est:
        cells[pos(est)] = "|"
    return "".join(cells)


def plain_line(s: Snapshot) -> str:
    parts = []
    for w in (*WHEELS, "ROAD"):
        v = s.wheels[w]
        parts.append(f"{w} {v.status} {_f(v.est)} [{_f(v.lo)}-{_f(v.hi)}]")
    faults = ", ".join(s.faults) if s.faults else "none"
    rates = " ".join(f"{k}={v:.0f}/s" for k, v in sorted(s.rates_hz.items()))
    return (" | ".join(parts) + f" | state {s.health.get('ServiceStateName', '-')} | faults: {faults} | "
            f"E2E errors: crc {s.crc_errors} counter {s.counter_errors} | {rates}")


STATUS_STYLE = {"VALID": "bold green", "DEGRADED": "yellow", "NOT_OBSERVABLE": "cyan", "INVALID": "bold red"}


def rich_renderable(s: Snapshot, title: str):
    from rich.console import Group
    from rich.panel import Panel
    from rich.table import Table
    from rich.text import Text

    t = Table(title=title, expand=False)
    for col in ("wheel", "status", "estimate", "bounds", f"0 {'friction':^{GAUGE - 8}} {MU_SCALE}", "utilised",
                "excitation"):
        t.add_column(col)
    for w in (*WHEELS, "ROAD"):
        v = s.wheels[w]
        t.add_row(w, Text(v.status, style=STATUS_STYLE.get(v.status, "")), _f(v.est), f"{_f(v.lo)} - {_f(v.hi)}",
                  gauge(v.est, v.lo, v.hi), _f(v.util), _f(v.exc, "{:.0%}"))
    h = s.health
    version = ".".join(_f(h.get(k, float("nan")), "{:.0f}") for k in ("SwVersionMajor", "SwVersionMinor",
                                                                       "SwVersionPatch"))
    faults = ", ".join(s.faults) if s.faults else "none"
    uptime = _f(h.get("Uptime", math.nan), "{:.1f}")
    lines = [f"service {h.get('ServiceStateName', '-')}, version {version}, uptime {uptime} s, "
             f"cycle mean {_f(h.get('CycleTimeMean', math.nan), '{:.1f}')} us max "
             f"{_f(h.get('CycleTimeMax', math.nan), '{:.1f}')} us, deadline misses "
             f"{_f(h.get('DeadlineMisses', math.nan), '{:.0f}')}",
             f"active faults: {faults}",
             f"E2E errors: CRC {s.crc_errors}, counter {s.counter_errors}; other frames {s.other_frames}",
             "rates: " + ", ".join(f"{k} {v:.0f}/s" for k, v in sorted(s.rates_hz.items()))
             + ("" if s.age_s is None else f"; last friction frame {s.age_s:.1f} s ago")]
    return Group(t, Panel(Text("\n".join(lines)), title="health"))
