"""Real SocketCAN where the host kernel has none: a small qemu guest with Debian's kernel.

``harness`` boots it (TCG, the host's root shared read-only over 9p, a writable tmpfs, ``can``,
``can_raw``, ``vcan`` loaded, ``vcan0`` and ``vcan1`` up) and runs one job script in it; the test
suite's ``vcan`` stage and ``mufric-ecu latency`` use it. Nothing here imports numba: the guest
pays ~20 s for every process that does.
"""
