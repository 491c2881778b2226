"""The command line's start-up and its last line of defence: what a user sees when anything goes wrong.

Start-up is fast because ``soarlab --help``/``--version`` import none of the simulation stack: checked
in a fresh interpreter, where nothing was imported before. Every failure is one line on stderr with a
distinct exit status: 2 for soarlab's own errors, 130 for Ctrl-C, 1 for anything else.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from soarlab import cli
from soarlab.cli import MAX_MESSAGE_CHARS, TRACEBACK_VARIABLE, build_parser, main
from soarlab.errors import ParameterError

HEAVY = ("numpy", "pandas", "matplotlib", "jsbsim", "numba", "pyarrow", "scipy")
ROOT = Path(__file__).resolve().parents[1]
SOARLAB = Path(sys.executable).with_name("soarlab")


def _imported_after(code: str) -> list[str]:
    """The heavy modules a fresh interpreter holds after running ``code``."""
    probe = f"import sys\n{code}\nprint(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(done.stdout.strip().splitlines()[-1].replace("'", '"'))


def test_help_and_version_import_nothing_heavy():
    assert _imported_after("from soarlab.cli import build_parser; build_parser(['--help'])") == []
    assert _imported_after("from soarlab.cli import build_parser; build_parser(['--version'])") == []


@pytest.mark.parametrize("command", cli.COMMANDS)
def test_every_command_module_imports_nothing_heavy(command):
    """So that listing a command in ``soarlab --help`` costs nothing: heavy imports wait for its handler
    (or for its own registration, which only runs when it is the command being run)."""
    assert _imported_after(f"import soarlab.commands.{command}") == []


def test_the_executable_prints_its_version_from_the_light_entry_point():
    """The installed executable, as a user runs it, answers ``--version``; what it loads to do so is
    only the entry point, which imports nothing heavy (why it answers at once; timing it belongs in
    ``benchmarks/``, not in a test a loaded machine can fail)."""
    done = subprocess.run([str(SOARLAB), "--version"], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0 and done.stdout.strip().startswith("soarlab ")
    assert _imported_after("from soarlab.cli import console_main") == []


def test_top_level_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    for command in cli.COMMANDS:
        assert f"    {command}" in text


def test_full_parser_registers_every_commands_options():
    parser = build_parser([], full=True)
    args = parser.parse_args(["export", "some/run", "--format", "igc"])
    assert (args.command, args.run, args.fmt, args.origin) == ("export", "some/run", "igc", "45,0,0")
    args = parser.parse_args(["polar", "--backend", "jsbsim"])
    assert args.backend == "jsbsim"


def test_selected_command_is_the_first_non_option():
    assert cli.selected_command(["--version"]) is None
    assert cli.selected_command(["run", "--seed", "3", "x.yaml"]) == "run"
    assert cli.selected_command(["-h", "runs"]) == "runs"


def _patch_handler(monkeypatch, error: BaseException) -> None:
    def handler(args):
        raise error

    monkeypatch.setattr("soarlab.commands.runs.handle", handler)


def test_ctrl_c_in_a_command_is_one_line_and_status_130(monkeypatch, capsys):
    _patch_handler(monkeypatch, KeyboardInterrupt())
    assert main(["runs"]) == 130
    assert capsys.readouterr().err == "soarlab runs: interrupted\n"


def test_ctrl_c_during_start_up_is_one_line_and_status_130(monkeypatch, capsys):
    """Ctrl-C while the command modules are still being imported (before any command is known)."""

    def interrupted(name):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli.importlib, "import_module", interrupted)
    assert main(["run", "x.yaml"]) == 130
    assert capsys.readouterr().err == "soarlab: interrupted\n"


def test_soarlabs_own_error_is_its_message_and_status_2(monkeypatch, capsys):
    _patch_handler(monkeypatch, ParameterError("--thing: expected a number, got 'x'"))
    assert main(["runs"]) == 2
    assert capsys.readouterr().err == "soarlab runs: error: --thing: expected a number, got 'x'\n"


def test_an_unexpected_error_is_one_bounded_line_naming_it_and_where(monkeypatch, capsys):
    _patch_handler(monkeypatch, RuntimeError("boom " * 500 + "\nsecond line"))
    assert main(["runs"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    line = err.rstrip("\n")
    assert line.startswith("soarlab runs: unexpected error: RuntimeError: boom boom")
    assert f"set {TRACEBACK_VARIABLE}=1 to see the traceback" in line
    assert "(in handler, test_cli.py:" in line  # the innermost frame (no soarlab frame raised it)
    message = line[len("soarlab runs: unexpected error: ") : line.index("... (in ")]
    assert len(message) + 3 == MAX_MESSAGE_CHARS


def test_the_traceback_variable_lets_the_exception_through(monkeypatch):
    _patch_handler(monkeypatch, RuntimeError("boom"))
    monkeypatch.setenv(TRACEBACK_VARIABLE, "1")
    with pytest.raises(RuntimeError, match="boom"):
        main(["runs"])


def test_a_usage_error_is_argparses_status_2(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["no_such_command"])
    assert stop.value.code == 2
    assert "invalid choice: 'no_such_command'" in capsys.readouterr().err


REFERENCE = ("--engine", "reference")


def test_ctrl_c_of_the_executable_mid_flight_prints_no_traceback(tmp_path):
    """A real SIGINT to ``soarlab run`` of the 1200 s long flight, two seconds in (imports done or
    under way): exit status 130, one line, no traceback. The readable loop flies it, which takes many
    seconds (the compiled engine can land it in under two, and then there is nothing to interrupt)."""
    out = tmp_path / "run"
    process = subprocess.Popen(
        [str(SOARLAB), "run", "scenarios/long_flight.yaml", "--out", str(out), "--no-figures", *REFERENCE],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, TRACEBACK_VARIABLE: ""},
    )
    time.sleep(2.0)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, (stdout, stderr)
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1] == "soarlab run: interrupted"
