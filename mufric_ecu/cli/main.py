"""``mufric-ecu``: entry point and subcommand dispatch.

Exit codes: 0 success, 2 usage or configuration error, 1 runtime failure; each
failure prints one line on stderr naming the file, line or key at fault.
"""

import argparse
import importlib
import sys

from .. import __version__
from ..errors import ConfigError, MufricError

# subcommand -> module in this package (each has ``add_parser(subparsers)`` and ``run(args)``)
COMMANDS = {
    "demo": "demo",
    "decode": "decode",
    "encode": "encode",
    "busload": "busload",
    "bench": "bench",
    "run": "run",
    "replay": "replay",
    "warmup": "warmup",
    "check": "check",
    "sim": "sim",
    "latency": "latency",
    "monitor": "monitor",
    "eval": "eval",
    "train": "train",
    "identify": "identify",
    "twins": "twins",
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser with every subcommand, or just ``only`` (so that ``mufric-ecu latency`` does not import
    the numba modules of ``bench``: processes in the test VM pay ~20 s for numba)."""
    p = argparse.ArgumentParser(
        prog="mufric-ecu",
        description="Real-time per-wheel tire-road friction estimation on a CAN gateway.",
        epilog="Run 'mufric-ecu <command> --help' for each command's options.",
    )
    p.add_argument("--version", action="version", version=f"mufric-ecu {__version__}")
    sub = p.add_subparsers(dest="command", metavar="<command>")
    sub.required = True
    for name, mod in COMMANDS.items():
        if only is None or name == only:
            importlib.import_module(f".{mod}", __package__).add_parser(sub)
    return p


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    cmd = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(cmd if cmd in COMMANDS else None)
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except ConfigError as exc:
        print(f"mufric-ecu {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except MufricError as exc:
        print(f"mufric-ecu {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"mufric-ecu {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
