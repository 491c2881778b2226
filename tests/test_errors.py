"""The shared input checks (soarlab/errors.py): a message naming the parameter, the bad value and
what was expected; numbers only, booleans refused although Python reads True as 1.0."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from soarlab.cli import main
from soarlab.errors import ParameterError, check_finite, check_non_negative, check_positive, check_range


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (True, "x_m: expected a finite number, got True (a boolean)"),
        (np.bool_(False), "x_m: expected a finite number, got np.False_ (a boolean)"),
        ("ten", "x_m: expected a finite number, got 'ten'"),
        (math.inf, "x_m: expected a finite number, got inf"),
        (None, "x_m: expected a finite number, got None"),
    ],
)
def test_what_is_not_a_finite_number_is_refused(value, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        check_finite("x_m", value)


def test_numbers_pass_as_floats():
    assert check_finite("x_m", 3) == 3.0 and isinstance(check_finite("x_m", 3), float)
    assert check_finite("x_m", np.float32(0.5)) == 0.5
    assert check_positive("V_mps", 1e-300) == 1e-300
    assert check_non_negative("w_mps", 0) == 0.0
    assert check_range("fraction", 1.0, 0.0, 1.0, low_open=True) == 1.0


def test_a_boolean_aircraft_option_is_an_error_not_one(capsys):
    """aircraft.options is a free mapping the schema cannot type (``isa`` is a real boolean there):
    ``rho_kgpm3: true`` used to fly at 1.0 kg/m^3."""
    scenario = Path(__file__).parents[1] / "scenarios" / "thermal_birth.yaml"
    code = main(["validate", str(scenario), "--set", "aircraft.options.rho_kgpm3=true"])
    assert code == 2
    assert "rho_kgpm3: expected a finite number, got True (a boolean)" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["batch", "S", "--rollouts", "0"], "argument --rollouts: expected a positive integer, got 0"),
        (["batch", "S", "--workers", "two"], "argument --workers: expected a positive integer, got 'two'"),
        (["compare", "S", "--rollouts", "-3"], "argument --rollouts: expected a positive integer, got -3"),
        (
            ["batch", "S", "--rollouts", "100000000000"],
            "argument --rollouts: expected at most 100000 roll-outs, got 100000000000",
        ),
        (
            ["convergence", "--rollouts", "100001"],
            "argument --rollouts: expected at most 100000 roll-outs, got 100001",
        ),
        (["convergence", "--workers", "0"], "argument --workers: expected a positive integer, got 0"),
        (["sweep", "S", "--max-retries", "-1"], "argument --max-retries: expected an integer >= 0, got -1"),
    ],
)
def test_counts_on_the_command_line_are_checked_by_option_name(args, message, capsys):
    """Before any file is read: the message names the option the user typed, not a parameter inside."""
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.rstrip().endswith(message)


def test_a_dask_scheduler_without_the_dask_executor_is_refused(capsys):
    """``--scheduler`` alone would be ignored and the sweep flown locally: refused by name, before the
    sweep file is even read."""
    assert main(["sweep", "no_such_sweep.yaml", "--scheduler", "tcp://127.0.0.1:8786"]) == 2
    assert capsys.readouterr().err == (
        "soarlab sweep: error: --scheduler tcp://127.0.0.1:8786: only used with --executor dask (the "
        "executor is 'process'); add --executor dask or drop --scheduler\n"
    )


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--fraction", "-0.5", "--fraction: must be in (0.0, 1.0], got -0.5"),
        ("--fraction", "nan", "--fraction: expected a finite number, got nan"),
        ("--tail-s", "0", "--tail-s: must be > 0, got 0.0"),
    ],
)
def test_convergence_names_its_own_options_in_errors(option, value, message, capsys, tmp_path):
    """The chain's parameters are checked under the names the user typed, before anything is flown."""
    out = tmp_path / "chain"
    assert main(["convergence", option, value, "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"soarlab convergence: error: {message}\n"
    assert not out.exists()
