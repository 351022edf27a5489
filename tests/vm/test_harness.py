"""The VM harness's host-side parts: the initramfs archive, and what it reports when it cannot run."""

import gzip
import shutil
import stat
import subprocess

import pytest

from mufric_ecu.vm import cpio, harness


def _parse_newc(data: bytes):
    """An independent reader of the newc format: {name: (mode, body)}."""
    out, i = {}, 0
    while True:
        assert data[i:i + 6] == b"070701"
        f = [int(data[i + 6 + 8 * k:i + 14 + 8 * k], 16) for k in range(13)]
        mode, size, namesize = f[1], f[6], f[11]
        i += 110
        name = data[i:i + namesize - 1].decode()
        i = (i + namesize + 3) & ~3
        body = data[i:i + size]
        i = (i + size + 3) & ~3
        if name == "TRAILER!!!":
            return out
        out[name] = (mode, body)


def test_newc_archive_round_trips():
    entries = [("bin", 0o755, None), ("bin/tool", 0o755, b"\x7fELF" + bytes(range(256)) * 3),
               ("init", 0o755, b"#!/bin/sh\necho hi\n"), ("bin/sh", 0o777, "busybox"), ("odd", 0o644, b"x")]
    got = _parse_newc(gzip.decompress(cpio.build(entries)))
    assert set(got) == {"bin", "bin/tool", "init", "bin/sh", "odd"}
    assert stat.S_ISDIR(got["bin"][0]) and stat.S_ISLNK(got["bin/sh"][0]) and got["bin/sh"][1] == b"busybox"
    assert got["bin/tool"][1] == entries[1][2] and stat.S_IMODE(got["init"][0]) == 0o755


@pytest.mark.skipif(shutil.which("busybox") is None and not __import__("os").path.exists("/bin/busybox"),
                    reason="busybox is installed by scripts/test-all with the VM packages")
def test_busybox_cpio_reads_our_archive(tmp_path):
    bb = shutil.which("busybox") or "/bin/busybox"
    (tmp_path / "a.cpio").write_bytes(gzip.decompress(cpio.build([("d", 0o755, None), ("d/f", 0o644, b"data")])))
    r = subprocess.run([bb, "cpio", "-t", "-F", str(tmp_path / "a.cpio")], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.split() == ["d", "d/f"]


def test_run_refuses_clearly_when_qemu_is_missing(monkeypatch, tmp_path):
    monkeypatch.setattr(shutil, "which", lambda name, path=None: None)
    ok, why = harness.availability()
    assert not ok and "qemu-system-x86_64, ip" in why and "apt-get install" in why and "iproute2" in why
    with pytest.raises(RuntimeError, match="cannot boot the SocketCAN VM"):
        harness.run("true", tmp_path)
