"""A minimal ``newc`` cpio writer (the initramfs format), so the harness needs no cpio binary."""

import gzip
import io
import stat


def _header(ino, mode, size, name, nlink=1):
    fields = (ino, mode, 0, 0, nlink, 0, size, 0, 0, 0, 0, len(name) + 1, 0)
    return b"070701" + b"".join(f"{f:08X}".encode() for f in fields) + name + b"\0"


def _pad(n):
    return b"\0" * ((4 - n % 4) % 4)


def build(entries) -> bytes:
    """gzip-compressed newc archive of ``entries``: (path, mode, data) with data bytes for files,
    ``None`` for directories, or a str target for symlinks."""
    out = io.BytesIO()
    for ino, (path, mode, data) in enumerate(entries, 1):
        name = path.encode()
        if data is None:
            body, m = b"", stat.S_IFDIR | mode
        elif isinstance(data, str):
            body, m = data.encode(), stat.S_IFLNK | 0o777
        else:
            body, m = data, stat.S_IFREG | mode
        h = _header(ino, m, len(body), name, 2 if data is None else 1)
        out.write(h + _pad(len(h)) + body + _pad(len(body)))
    trailer = _header(0, 0, 0, b"TRAILER!!!")
    out.write(trailer + _pad(len(trailer)))
    return gzip.compress(out.getvalue(), compresslevel=6, mtime=0)
