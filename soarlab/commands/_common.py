"""Options shared by the commands that take a scenario file."""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable


def _int_at_least(minimum: int, expected: str):
    """An argparse ``type`` for counts: argparse prefixes the option's name to the message."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value

    return parse


def guarded(handler: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """``handler`` with any exception that is not soarlab's own (nor Ctrl-C, nor an exit) turned into a
    SoarlabError naming its type and (shortened) message, so that the command line shows an error, not
    a traceback, whatever a library raises. The original stays chained (``__cause__``) for debugging."""

    @functools.wraps(handler)
    def run(args: argparse.Namespace) -> int:
        from soarlab.errors import SoarlabError, short_text

        try:
            return handler(args)
        except (SoarlabError, KeyboardInterrupt, SystemExit):
            raise
        except Exception as error:  # a library's error the checks did not foresee
            raise SoarlabError(
                f"unexpected {type(error).__name__}: {short_text(str(error), 500)} (not a known input "
                "error: please report it with the command line)"
            ) from error

    return run


positive_int = _int_at_least(1, "a positive integer")
MAX_WORKERS = 1024
"""Worker processes at most: more would exhaust the process table long before they helped."""


def worker_count(text: str) -> int:
    """An argparse ``type`` for ``--workers``: a positive integer up to ``MAX_WORKERS``."""
    value = positive_int(text)
    if value > MAX_WORKERS:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_WORKERS} worker processes, got {value}")
    return value


non_negative_int = _int_at_least(0, "an integer >= 0")


def rollout_count(text: str) -> int:
    """An argparse ``type`` for ``--rollouts``: a positive integer up to ``batch.MAX_ROLLOUTS``."""
    from soarlab.batch import MAX_ROLLOUTS

    value = positive_int(text)
    if value > MAX_ROLLOUTS:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_ROLLOUTS} roll-outs, got {value}")
    return value


def add_rollout_arguments(parser: argparse.ArgumentParser, default: int, per: str) -> None:
    """``--rollouts`` (``per``: what each count is of) and ``--workers``, as the batch commands take them."""
    parser.add_argument(
        "--rollouts", type=rollout_count, default=default, metavar="N", help=f"roll-outs {per} ({default})"
    )
    parser.add_argument(
        "--workers",
        type=worker_count,
        default=None,
        metavar="N",
        help="worker processes (default: CPU count)",
    )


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


def origins_from_args(args: argparse.Namespace) -> dict[str, str]:
    """The scenario keys the command line set, each named by the option that set it."""
    from soarlab.scenario.load import override_origins

    return override_origins(args.overrides, seed=args.seed, backend=args.backend)


def build_from_args(args: argparse.Namespace):
    """The scenario and its built flight (``soarlab.batch.build_flight``: every check
    ``validate`` makes, ``run``, ``batch`` and ``sweep`` make too), errors naming the option that set
    a key."""
    from soarlab.batch import build_flight

    scenario = load_from_args(args)
    return scenario, build_flight(scenario, origins_from_args(args))
