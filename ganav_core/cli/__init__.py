"""`ganav`: the core command line. Each subcommand lives in its own module here.

A module registers itself with `register(subparsers)` and sets `func(args) -> int` on its parser.
A GanavError anywhere becomes one line on stderr and exit status 2; no traceback. So does a file-system
error (OSError) no command anticipated: the line names the path.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import GanavError, os_error_line

# Subcommand modules, in the order `ganav --help` lists them.
COMMAND_MODULES = ["model_info", "train", "eval", "predict", "export", "sim", "bag", "bench"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ganav", description="GA-Nav terrain segmentation: core tools")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GanavError as exc:
        print(f"ganav {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"ganav {args.command}: error: {os_error_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ganav {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
