"""The ``elgen`` command. Each subcommand lives in its own module here and exposes ``register(subparsers)``.

Exit codes: 0 success; 1 a check or verification failed; 2 bad input; 3 run-time failure.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback

from ..errors import ElgenError
from .version import VersionAction

COMMANDS = ["check", "design", "codegen", "simulate", "verify", "sweep", "compare", "tune", "paper", "examples", "fmu",
            "cosim", "cache"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="elgen",
        description="Event-triggered leader-follower consensus of networked Euler-Lagrange agents: "
                    "model checks, gain design, generated C, simulation, Lyapunov verification.")
    parser.add_argument("--version", action=VersionAction)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


# Commands that hold nothing at exit that the interpreter's teardown would release (no worker pools, no
# temporary folders left to finalizers): the console script ends them with os._exit after flushing, which
# saves the teardown of casadi, numpy and scipy (about 0.1 s).
FAST_EXIT = ("simulate",)
_command: str | None = None


def main(argv: list[str] | None = None) -> int:
    global _command
    parser = build_parser()
    args = parser.parse_args(argv)
    _command = args.command
    try:
        return int(args.run(args) or 0)
    except ElgenError as exc:
        print(f"elgen {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"elgen {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # a bug in elgen, not bad input: say so, keep the details on request
        if os.environ.get("ELGEN_DEBUG"):
            traceback.print_exc()
        print(f"elgen {args.command}: internal error: {type(exc).__name__}: {exc}\n"
              "(set ELGEN_DEBUG=1 for the traceback, and please report it)", file=sys.stderr)
        return 3


def entry() -> None:
    """The ``elgen`` console script and ``python -m elgen``: main(), then the exit (see FAST_EXIT)."""
    code = main()
    if _command in FAST_EXIT:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except OSError:            # a closed pipe: nothing more to say
            pass
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
