"""Options shared by the commands that take a scenario file."""

from __future__ import annotations

import argparse


def positive_int(text: str) -> int:
    """argparse ``type`` for counts (``--rollouts``, ``--workers``): argparse names the option."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def non_negative_int(text: str) -> int:
    """argparse ``type`` for ``--max-retries``."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", metavar="SCENARIO.yaml", help="scenario file (see scenarios/)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        help="override any scenario key, e.g. --set controller.params.epsilon=0.05 (repeatable; "
        "the value is read as YAML)",
    )
    parser.add_argument("--seed", type=int, default=None, help="override the scenario seed")
    parser.add_argument("--backend", default=None, help="override the aircraft backend (pointmass, jsbsim)")


def load_from_args(args: argparse.Namespace):
    from soarlab.scenario import load_scenario

    return load_scenario(args.scenario, args.overrides, seed=args.seed, backend=args.backend)
