"""The ``soarlab`` command line. Each sub-command lives in ``soarlab.commands.<name>``."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from soarlab import __version__
from soarlab.errors import SoarlabError

COMMANDS = ("polar", "run", "validate", "batch", "convergence", "figures", "compare", "sweep")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="soarlab",
        description=(
            "soarlab: a flight testbed for autonomous thermal soaring. Allen (2006) thermals, the "
            "Beeler (2003) point-mass glider and a JSBSim 6-DOF glider behind one interface, flown "
            "by the online Q-learning controller of Lecarpentier et al. (2017) or by baselines."
        ),
        epilog="Run 'soarlab COMMAND --help' for the options of one command.",
    )
    parser.add_argument("--version", action="version", version=f"soarlab {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"soarlab.commands.{name}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except SoarlabError as error:
        print(f"soarlab {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"soarlab {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
