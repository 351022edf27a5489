"""can-utils' player and recorder wrapped (canio/canutils.py). On a real interface they run in the SocketCAN
stage (tests/vcan); here what a user sees when they cannot: a missing tool, an interface they cannot open."""

import pytest

from mufric_ecu.canio import canutils
from mufric_ecu.canio.candump import CandumpWriter, read_candump
from mufric_ecu.errors import BusError


def _trace(tmp_path):
    with CandumpWriter(tmp_path / "t.log", "vcan0") as w:
        for k in range(3):
            w.write(1_000_000_000 + k * 1_000_000, 0x100, bytes(8))
    return read_candump(tmp_path / "t.log")


def test_a_missing_tool_names_the_package(monkeypatch, tmp_path):
    monkeypatch.setattr(canutils.shutil, "which", lambda name: None)
    with pytest.raises(BusError, match=r"canplayer not found: install Debian's can-utils"):
        canutils.canplay(_trace(tmp_path), "vcan0")
    with pytest.raises(BusError, match=r"candump not found"):
        canutils.Candump("vcan0", "/nonexistent/x.log")


def test_an_interface_that_cannot_be_opened_is_a_bus_error_with_the_tools_words(tmp_path):
    # no such interface (and on these build machines no CAN at all): both tools exit at once with their reason
    with pytest.raises(BusError, match=r"canplayer on nosuchcan0 failed \(exit \d+\): .+"):
        canutils.canplay(_trace(tmp_path), "nosuchcan0")
    with pytest.raises(BusError, match=r"candump on nosuchcan0 exited: .+"):
        canutils.Candump("nosuchcan0", tmp_path / "rec.log")
