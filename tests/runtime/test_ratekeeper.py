"""The deadline-miss log (runtime/ratekeeper.py): each miss's cause from the cycle before it."""

from mufric_ecu.runtime.ratekeeper import MISS_LOG, TimingStats

PERIOD = 1_000_000


def _run(stats, cycles):
    """``cycles``: (compute_ns, late_ns) per cycle, in order; a miss wherever late > PERIOD, as the loop counts."""
    for compute, late in cycles:
        stats.add(compute, late, 0)
        if late > PERIOD:
            stats.miss(late)


def test_a_miss_after_a_long_cycle_and_a_late_wake_up_are_told_apart():
    s = TimingStats(capacity=64)
    _run(s, [(80_000, 20_000)] * 5 + [(3_200_000, 30_000), (80_000, 2_230_000)]  # ran into the next deadline
         + [(80_000, 20_000)] * 5 + [(80_000, 2_500_000)]  # waited, woke 2.5 ms late
         + [(80_000, 20_000)] * 3)
    c = s.miss_causes(PERIOD)
    assert s.deadline_misses == 2
    assert (c["logged"], c["previous_cycle"], c["late_wake_up"]) == (2, 1, 1)
    assert c["late_us_max"] == 2500.0 and c["previous_compute_us_max"] == 3200.0


def test_the_log_keeps_the_last_misses_and_counts_all():
    s = TimingStats(capacity=16)
    _run(s, [(50_000, 1_500_000)] * (MISS_LOG + 10))
    c = s.miss_causes(PERIOD)
    assert s.deadline_misses == MISS_LOG + 10 and c["logged"] == MISS_LOG
    assert c["late_wake_up"] == MISS_LOG  # short cycles, each woken late


def test_no_miss_no_causes():
    s = TimingStats()
    _run(s, [(80_000, 20_000)] * 10)
    c = s.miss_causes(PERIOD)
    assert c["logged"] == 0 and c["late_us_max"] is None
