"""Fixed-rate scheduling on an absolute monotonic schedule, with timing statistics.

Sleep until shortly before the deadline, then spin (bounded) to it: plain sleeps overshoot by the
timer slack (50 us by default, docs/references.md). An overrun is counted and the
schedule skips ahead to the next future deadline: never a burst of catch-up cycles.
"""

import time

import numpy as np

SPIN_NS = 150_000  # wake this early and spin the rest (timer slack is 50 us by default)
MAX_SPIN_NS = 1_000_000  # never spin longer than this (RT throttling)
MISS_LOG = 4096  # deadline misses logged with their cause (TimingStats.miss)


class TimingStats:
    """Preallocated ring buffers of per-cycle figures (ns), and counters."""

    def __init__(self, capacity: int = 65536):
        self.compute_ns = np.zeros(capacity, np.int64)
        self.jitter_ns = np.zeros(capacity, np.int64)
        self.latency_ns = np.zeros(capacity, np.int64)
        self.n = 0
        self.capacity = capacity
        self.deadline_misses = 0
        self.overruns = 0
        self.period_start = 0  # index where the current health period began
        # the last MISS_LOG deadline misses: each one's wake-up lateness, the time from the cycle before's end to
        # this one's deadline (did that cycle run into it, or did the loop wake up late?), and that cycle's compute
        self.miss_late_ns = np.zeros(MISS_LOG, np.int64)
        self.miss_slack_ns = np.zeros(MISS_LOG, np.int64)
        self.miss_prev_compute_ns = np.zeros(MISS_LOG, np.int64)

    def add(self, compute_ns: int, jitter_ns: int, latency_ns: int):
        i = self.n % self.capacity
        self.compute_ns[i] = compute_ns
        self.jitter_ns[i] = jitter_ns
        self.latency_ns[i] = latency_ns
        self.n += 1

    def miss(self, late_ns: int, slack_ns: int):
        """Count a deadline miss of the cycle just added: its lateness ``late_ns``, and ``slack_ns`` from the end
        of the cycle before to this one's deadline (negative: that cycle ended after it). Logged."""
        j = self.deadline_misses % MISS_LOG
        self.deadline_misses += 1
        self.miss_late_ns[j] = late_ns
        self.miss_slack_ns[j] = slack_ns
        self.miss_prev_compute_ns[j] = self.compute_ns[(self.n - 2) % self.capacity] if self.n >= 2 else 0

    def miss_causes(self, margin_ns: int = SPIN_NS) -> dict:
        """The logged misses by cause: ``previous_cycle`` where the cycle before left less than ``margin_ns``
        before this one's deadline (the loop could not wait: it spins the last SPIN_NS), ``late_wake_up`` where
        the loop was waiting and woke up late (the scheduler, or the hypervisor, ran something else)."""
        k = min(self.deadline_misses, MISS_LOG)
        ran_into = self.miss_slack_ns[:k] < margin_ns
        late = self.miss_late_ns[:k]
        return {"logged": int(k), "previous_cycle": int(ran_into.sum()), "late_wake_up": int((~ran_into).sum()),
                "late_us_p50": float(np.median(late)) / 1e3 if k else None,
                "late_us_max": float(late.max()) / 1e3 if k else None,
                "previous_compute_us_max": float(self.miss_prev_compute_ns[:k].max()) / 1e3 if k else None}

    def window(self, arr, since: int):
        """Values recorded since cycle index ``since`` (bounded by the ring's capacity)."""
        k = min(self.n - since, self.capacity)
        if k <= 0:
            return arr[:0]
        end = self.n % self.capacity
        if end >= k:
            return arr[end - k:end]
        return np.concatenate([arr[self.capacity - (k - end):], arr[:end]])

    def summary(self, since: int = 0) -> dict:
        out: dict[str, int | dict[str, float]] = {"cycles": self.n, "deadline_misses": self.deadline_misses,
                                                  "overruns": self.overruns}
        for name in ("compute_ns", "jitter_ns", "latency_ns"):
            a = self.window(getattr(self, name), since)
            if a.size:
                out[name.replace("_ns", "_us")] = {"p50": float(np.median(a)) / 1e3,
                                                   "p99": float(np.percentile(a, 99)) / 1e3,
                                                   "p999": float(np.percentile(a, 99.9)) / 1e3,
                                                   "max": float(a.max()) / 1e3, "mean": float(a.mean()) / 1e3}
        return out


class RateKeeper:
    def __init__(self, rate_hz: float, clock=time.monotonic_ns, sleep=time.sleep):
        self.period_ns = int(round(1e9 / rate_hz))
        self.clock = clock
        self.sleep = sleep
        self.next_ns: int | None = None  # set by start()
        self.overruns = 0

    def start(self, now_ns=None):
        now = self.clock() if now_ns is None else now_ns
        self.next_ns = now + self.period_ns

    def wait(self) -> int:
        """Block until the next deadline; returns how late we woke (ns, >= 0)."""
        deadline = self.next_ns
        assert deadline is not None  # start() first
        now = self.clock()
        remaining = deadline - now
        if remaining > SPIN_NS:
            self.sleep((remaining - SPIN_NS) / 1e9)
        spin_end = min(deadline, self.clock() + MAX_SPIN_NS)
        now = self.clock()
        while now < spin_end:
            self.sleep(0)  # yields the GIL to other threads (player, listener) without a timer sleep
            now = self.clock()
        late = max(now - deadline, 0)
        self._advance(now)
        return late

    def wait_input(self, poll) -> tuple[int, bool]:
        """Input-synchronised wait: start the cycle as soon as ``poll(timeout_s)`` reports input, but not
        before half a period after the last start (two frames of one sample must not make two cycles),
        and at the latest at the fallback deadline (last start + 1.5 periods) when no input comes.
        Returns (how late past the fallback deadline, whether input triggered it); the schedule is
        re-anchored to each start."""
        assert self.next_ns is not None  # start() first
        last = self.next_ns - self.period_ns  # the previous cycle's nominal start
        earliest = last + self.period_ns // 2
        fallback = last + self.period_ns + self.period_ns // 2
        now = self.clock()
        if earliest - now > 0:
            self.sleep((earliest - now) / 1e9)
        now = self.clock()
        got = False
        if fallback > now:
            got = poll((fallback - now) / 1e9)
            now = self.clock()
        late = 0 if got else max(now - fallback, 0)
        if not got and late > self.period_ns:
            self.overruns += int(late // self.period_ns)
        self.next_ns = now + self.period_ns
        return late, got

    def _advance(self, now):
        assert self.next_ns is not None
        self.next_ns += self.period_ns
        if now >= self.next_ns:  # overran: skip the missed cycles, do not burst
            missed = (now - self.next_ns) // self.period_ns + 1
            self.overruns += int(missed)
            self.next_ns += missed * self.period_ns
