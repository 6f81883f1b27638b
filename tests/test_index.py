"""`python -m cacda_bench` lists the bench's commands, each of which answers --help; anything else given to
it is refused, exit 2."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from cacda_bench.__main__ import COMMANDS, main


def test_every_listed_command_is_a_module_with_a_main(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 0
    out = capsys.readouterr().out
    for command, _ in COMMANDS:
        module = command.split()[0]
        assert f"python -m {command}" in out
        mod = importlib.import_module(module)
        if not hasattr(mod, "main"):  # a package: its __main__
            mod = importlib.import_module(f"{module}.__main__")
        assert callable(mod.main)


def test_an_unknown_word_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate"]) == 2
    assert "'evaluate' is not a command" in capsys.readouterr().err


def test_it_runs_as_a_module() -> None:
    r = subprocess.run([sys.executable, "-m", "cacda_bench"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "python -m cacda_bench.eval SCENE" in r.stdout
