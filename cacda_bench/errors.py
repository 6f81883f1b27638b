"""Exceptions the user can cause; the CLIs turn them into a message and exit code 2."""

from __future__ import annotations


class UserInputError(ValueError):
    """Bad input from the user: a file, a name or a value. The message names it and the problem."""


class SimulationUnstable(RuntimeError):
    """The physics went unstable (a MuJoCo warning or a non-finite state), naming the UAV and time."""
