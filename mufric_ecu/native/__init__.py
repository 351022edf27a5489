"""Native (C) reference code for the timing benchmark: step_ref.c is a C port of the estimator step,
compiled at bench time (tools/bench_native.py). Nothing in the service uses it."""
