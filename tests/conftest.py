"""Shared fixtures: the bundled real Ford Fusion logs (fixtures/real/ford_fusion_2017/, MIT licence)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORD_DIR = ROOT / "fixtures" / "real" / "ford_fusion_2017"
FORD_LOGS = sorted(FORD_DIR.glob("*.candump.gz"))


@pytest.fixture(scope="session")
def ford_logs():
    if len(FORD_LOGS) != 4:
        pytest.fail(f"expected the 4 bundled Ford logs under {FORD_DIR}, found {len(FORD_LOGS)}")
    return FORD_LOGS
