"""The deadline-miss log (runtime/ratekeeper.py): each miss's cause from the cycle before it, with the schedule
of the loop itself (RateKeeper on a simulated clock, as the service's loop uses it)."""

from mufric_ecu.runtime.ratekeeper import MISS_LOG, RateKeeper, TimingStats

PERIOD = 1_000_000


class _Clock:
    def __init__(self):
        self.t = 0
        self.oversleep = 0  # the next sleep returns this much late (the scheduler ran something else)

    def __call__(self):
        return self.t

    def sleep(self, s):
        self.t += max(int(s * 1e9), 1_000) + self.oversleep  # sleep(0), the spin's yield, takes a microsecond
        self.oversleep = 0


def _loop(cycles):
    """The service's loop on a simulated clock: ``cycles`` of (how late its sleep returns, compute) in ns. Returns
    its stats, misses counted and logged as the service does."""
    clock = _Clock()
    rate = RateKeeper(1e9 / PERIOD, clock=clock, sleep=clock.sleep)
    stats = TimingStats(capacity=64)
    rate.start()
    t_prev_done = clock()
    for delay, compute in cycles:
        clock.oversleep = delay
        late = rate.wait()
        t_wake = clock()
        clock.t += compute
        t_done = clock()
        stats.add(t_done - t_wake, late, 0)
        if late > PERIOD:
            stats.miss(late, (t_wake - late) - t_prev_done)
        t_prev_done = t_done
    return stats


def test_a_miss_after_a_long_cycle_and_a_late_wake_up_are_told_apart():
    s = _loop([(0, 80_000)] * 5 + [(0, 3_200_000), (0, 80_000)]  # ran past the next deadlines
              + [(0, 80_000)] * 5 + [(2_500_000, 80_000)]  # waited, woke 2.5 ms late
              + [(0, 80_000)] * 3)
    c = s.miss_causes()
    assert c["logged"] == s.deadline_misses >= 2
    assert c["late_wake_up"] == 1 and c["previous_cycle"] == c["logged"] - 1
    assert c["previous_compute_us_max"] == 3200.0


def test_a_late_wake_up_right_after_a_miss_is_a_late_wake_up():
    # the schedule skips ahead after a miss: the next deadline is not the last one plus a period (a cold review
    # found the first version of the log counting the second of two late wake-ups as the previous cycle's)
    s = _loop([(0, 80_000)] * 3 + [(2_350_000, 80_000), (1_350_000, 80_000)] + [(0, 80_000)] * 3)
    c = s.miss_causes()
    assert (c["logged"], c["previous_cycle"], c["late_wake_up"]) == (2, 0, 2)


def test_the_log_keeps_the_last_misses_and_counts_all():
    s = TimingStats(capacity=16)
    for _ in range(MISS_LOG + 10):
        s.add(50_000, 1_500_000, 0)
        s.miss(1_500_000, 400_000)
    c = s.miss_causes()
    assert s.deadline_misses == MISS_LOG + 10 and c["logged"] == MISS_LOG
    assert c["late_wake_up"] == MISS_LOG


def test_no_miss_no_causes():
    s = _loop([(0, 80_000)] * 10)
    c = s.miss_causes()
    assert c["logged"] == 0 and c["late_us_max"] is None
