"""Shared fixtures: paths to the shared real data (read in place, as shared/README.md allows)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
FORD_DIR = SHARED / "real" / "ford_fusion_2017"
FORD_LOGS = sorted(FORD_DIR.glob("*.candump")) if FORD_DIR.is_dir() else []


@pytest.fixture(scope="session")
def ford_logs():
    if not FORD_LOGS:
        pytest.fail(f"shared Ford logs not found under {FORD_DIR}")
    return FORD_LOGS
