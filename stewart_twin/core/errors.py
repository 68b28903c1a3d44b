"""Exceptions that the CLI turns into a one-line message and a non-zero exit code."""

from __future__ import annotations


class UserError(Exception):
    """Bad input from the user (file, field, value): message names where and what is allowed."""


class ConvergenceError(RuntimeError):
    """A numerical iteration (forward kinematics, trim) did not converge."""


class SimulationError(RuntimeError):
    """The physics simulation diverged or raised a MuJoCo warning."""
