"""The candump reader's fast path: one njit pass over a whole trace's bytes.

It takes the lines it can read exactly - the canonical ``(<sec>.<frac>) <channel> <id>#<frame>`` form that
candump -L, canplayer and python-can write - and writes their frames straight into the frame buffer's rows.
Every other line (anything malformed, unusual or ambiguous: a non-ASCII byte, a control character, a '.'
separator in the data, an over-long timestamp, a 17th channel) is left to the readable line parser in
candump.py, which reads it or names the fault: the fast path only has to be right on what it accepts, and a
line it is unsure of costs that line's Python parse, nothing else.
"""

import numpy as np

from ..jit import njit
from .frames import (
    CAN_EFF_FLAG,
    CAN_EFF_MASK,
    CAN_ERR_FLAG,
    CAN_RTR_FLAG,
    CANFD_BRS,
    CANFD_FDF,
    OFF_DATA,
    OFF_FLAGS,
    OFF_LEN,
)

# per line: what the scan made of it
L_FRAME = 0  # read: its frame is in its row
L_SLOW = 1  # left to the line parser
MAX_CHANNELS = 16
MAX_CHANNEL_BYTES = 64
_MAX_SEC_DIGITS = 10  # seconds * 1e9 stays inside int64 (longer ones go to the line parser)


@njit(inline="always")
def _space(b):
    """str.isspace() on an ASCII byte (str.split and str.strip split and strip on these)."""
    return b == 32 or (9 <= b <= 13) or (28 <= b <= 31)


@njit(inline="always")
def _hex(b):
    if 48 <= b <= 57:
        return b - 48
    if 65 <= b <= 70:
        return b - 55
    if 97 <= b <= 102:
        return b - 87
    return -1


@njit(inline="always")
def _fd_length(n):
    return n <= 8 or n == 12 or n == 16 or n == 20 or n == 24 or n == 32 or n == 48 or n == 64


@njit
def _channel(data, a, b, tab, tab_len, n_tab):
    """The channel token data[a:b] as an index into the table (added when new); -1 when the table is full or
    the name too long."""
    n = b - a
    if n > MAX_CHANNEL_BYTES:
        return -1
    for c in range(n_tab[0]):
        if tab_len[c] != n:
            continue
        same = True
        for j in range(n):
            if tab[c, j] != data[a + j]:
                same = False
                break
        if same:
            return c
    if n_tab[0] >= MAX_CHANNELS:
        return -1
    c = n_tab[0]
    for j in range(n):
        tab[c, j] = data[a + j]
    tab_len[c] = n
    n_tab[0] += 1
    return c


@njit
def _frame(data, a, b, row):
    """The frame token data[a:b] into ``row`` (the frame buffer's layout); False where the line parser must
    decide."""
    h = a
    while h < b and data[h] != 35:  # '#'
        h += 1
    nid = h - a
    if h >= b or (nid != 3 and nid != 8):
        return False
    can_id = 0
    for j in range(a, h):
        d = _hex(data[j])
        if d < 0:
            return False
        can_id = can_id * 16 + d
    extended = nid == 8
    error = extended and (can_id & CAN_ERR_FLAG) != 0
    if extended:
        can_id &= CAN_EFF_MASK
        extended = not error
    elif can_id > 0x7FF:
        return False
    p = h + 1
    fd = brs = rtr = False
    if p < b and data[p] == 35:  # '##': CAN FD, then the flags nibble
        fd = True
        if p + 1 >= b:
            return False
        fl = _hex(data[p + 1])
        if fl < 0:
            return False
        brs = (fl & CANFD_BRS) != 0
        p += 2
    elif p < b and (data[p] == 82 or data[p] == 114):  # 'R' / 'r': remote, whatever follows
        rtr = True
        p = b
    nd = b - p
    if nd % 2:
        return False
    n = nd // 2
    if (fd and not _fd_length(n)) or (not fd and n > 8):
        return False
    for j in range(n):
        hi = _hex(data[p + 2 * j])
        lo = _hex(data[p + 2 * j + 1])
        if hi < 0 or lo < 0:
            return False  # '.' separators among them too
        row[OFF_DATA + j] = hi * 16 + lo
    cid = can_id
    if extended:
        cid |= CAN_EFF_FLAG
    if rtr:
        cid |= CAN_RTR_FLAG
    if error:
        cid |= CAN_ERR_FLAG
    for j in range(4):
        row[j] = (cid >> (8 * j)) & 0xFF
    row[OFF_LEN] = n
    row[OFF_FLAGS] = (CANFD_FDF | (CANFD_BRS if brs else 0)) if fd else 0
    return True


@njit
def _timestamp(data, a, b):
    """The timestamp token data[a:b] in ns, or -1 where the line parser must decide."""
    if b - a < 3 or data[a] != 40 or data[b - 1] != 41:  # '(' ... ')'
        return -1
    sec = 0
    j = a + 1
    nsec = 0
    while j < b - 1 and 48 <= data[j] <= 57:
        sec = sec * 10 + (data[j] - 48)
        nsec += 1
        j += 1
    if nsec == 0 or nsec > _MAX_SEC_DIGITS:
        return -1
    frac = 0
    nfrac = 0
    if j < b - 1:
        if data[j] != 46:  # '.'
            return -1
        j += 1
        while j < b - 1 and 48 <= data[j] <= 57:
            frac = frac * 10 + (data[j] - 48)
            nfrac += 1
            j += 1
        if j != b - 1 or nfrac == 0 or nfrac > 9:
            return -1
    for _ in range(9 - nfrac):
        frac *= 10
    return sec * 1_000_000_000 + frac


@njit
def scan(data, rows, t_ns, kind, line_no, lo, hi, chan, tab, tab_len, n_tab):
    """Every non-blank line of ``data`` (a candump -L file's bytes) into one slot, in order: kind[k] L_FRAME
    with its frame in rows[k], its time in t_ns[k] and its channel's table index in chan[k]; or L_SLOW. For
    every slot its 1-based line number and the line's byte span [lo, hi) (stripped). Returns the slot count."""
    n = data.size
    k = 0
    i = 0
    ln = 0
    starts = np.empty(5, np.int64)  # the line's tokens (at most 4 are read; a 5th makes it the parser's)
    ends = np.empty(5, np.int64)
    while i <= n:
        j = i
        while j < n and data[j] != 10:
            j += 1
        ln += 1
        a, b = i, j
        i = j + 1
        while a < b and _space(data[a]):
            a += 1
        while b > a and _space(data[b - 1]):
            b -= 1
        if a == b:
            continue
        line_no[k] = ln
        lo[k] = a
        hi[k] = b
        kind[k] = L_SLOW
        # tokens: runs of non-space bytes; any byte outside printable ASCII sends the line to the parser
        nt = 0
        p = a
        ok = True
        while p < b:
            c = data[p]
            if _space(c):
                p += 1
                continue
            if nt == 5:
                ok = False
                break
            starts[nt] = p
            while p < b and not _space(data[p]):
                if data[p] < 33 or data[p] > 126:
                    ok = False
                p += 1
            ends[nt] = p
            nt += 1
        if ok and nt == 4:  # a direction python-can's writer may append: " R" or " T"
            if ends[3] - starts[3] == 1 and (data[starts[3]] == 82 or data[starts[3]] == 84):
                nt = 3
        if not ok or nt != 3:
            k += 1
            continue
        t = _timestamp(data, starts[0], ends[0])
        if t < 0:
            k += 1
            continue
        c = _channel(data, starts[1], ends[1], tab, tab_len, n_tab)
        if c < 0:
            k += 1
            continue
        rows[k, :] = 0
        if _frame(data, starts[2], ends[2], rows[k]):
            kind[k] = L_FRAME
            t_ns[k] = t
            chan[k] = c
        else:
            rows[k, :] = 0
        k += 1
    return k


@njit
def count_lines(data):
    """(number of b'\\n'-separated lines, of them not blank) - the slots scan() needs."""
    n = data.size
    lines = 1
    nonblank = 0
    seen = False
    for i in range(n):
        b = data[i]
        if b == 10:
            lines += 1
            if seen:
                nonblank += 1
            seen = False
        elif not _space(b):
            seen = True
    if seen:
        nonblank += 1
    return lines, nonblank
