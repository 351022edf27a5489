"""systemd's notify protocol (sd_notify(3)) without libsystemd: datagrams to $NOTIFY_SOCKET."""

import os
import socket


class Notifier:
    """READY=1, WATCHDOG=1, STATUS=..., STOPPING=1. A no-op when not started by systemd."""

    def __init__(self, env=None):
        env = os.environ if env is None else env
        addr = env.get("NOTIFY_SOCKET", "")
        self.sock: socket.socket | None = None
        self.addr: str | None = None  # set together with sock
        if addr:
            if addr.startswith("@"):
                addr = "\0" + addr[1:]  # abstract namespace
            self.addr = addr
            self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
            self.sock.setblocking(False)
        usec = env.get("WATCHDOG_USEC", "")
        pid = env.get("WATCHDOG_PID", "")
        ours = not pid or pid == str(os.getpid())
        self.watchdog_ns = int(usec) * 1000 if usec.isdigit() and ours else 0
        self.sent = 0
        self.errors = 0

    @property
    def enabled(self) -> bool:
        return self.sock is not None

    def send(self, text: str) -> bool:
        if self.sock is None:
            return False
        assert self.addr is not None
        try:
            self.sock.sendto(text.encode(), self.addr)
            self.sent += 1
            return True
        except OSError:
            self.errors += 1  # systemd gone or socket full: never stall the loop for it
            return False

    def ready(self, status=""):
        return self.send("READY=1" + (f"\nSTATUS={status}" if status else ""))

    def watchdog(self):
        return self.send("WATCHDOG=1")

    def status(self, text):
        return self.send(f"STATUS={text}")

    def stopping(self):
        return self.send("STOPPING=1")
