"""Zero allocation in steady state, both parts, each with a positive control (benchmarks/alloc_check.py)."""

import json
import subprocess
import sys

import pytest


@pytest.fixture(scope="module")
def alloc():
    r = subprocess.run([sys.executable, "-m", "mufric_ecu.benchmarks.alloc_check"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_no_nrt_allocation_inside_the_step(alloc):
    assert alloc["control_allocations"] >= 1000  # the counter works
    assert alloc["in_step_allocations"] == 0


def test_python_boundary_boxing_all_freed(alloc):
    assert alloc["boxing_allocs_per_call"] > 0  # boxing is counted (one per array argument)
    assert alloc["boxing_unfreed"] == 0


def test_python_memory_flat_around_the_stepping_loop(alloc):
    assert alloc["control_py_blocks_growth"] >= alloc["n_calls"]
    assert alloc["py_blocks_growth"] <= 50  # a few interpreter-internal blocks, not one per call
