"""Errors and warnings of the workbench: the ground floor that every module stands on.

Every error names the object and the parameter, what was expected and what came, so that a
user's script fails with a message that can be acted on.
"""

from __future__ import annotations


class WorkbenchError(Exception):
    """Base class of every error raised by the workbench."""


class DimensionError(WorkbenchError, ValueError):
    """An array has the wrong shape or size (the message gives the expected and received)."""


class NonFiniteError(WorkbenchError, ValueError):
    """An array holds NaN or infinity where finite numbers are required."""


class ImproperError(WorkbenchError, ValueError):
    """A transfer function has more zeros than poles where a proper one is required."""


class TimeDomainError(WorkbenchError, ValueError):
    """A continuous-time object was given where a discrete one is required, or the reverse,
    or two discrete objects have different sampling periods."""


class UnstableSystemError(WorkbenchError, ValueError):
    """A system is unstable where the computation needs a stable one (e.g. an H-infinity norm)."""


class NotDesignedError(WorkbenchError, RuntimeError):
    """A learning operator was used before ``design()`` was called."""


class SolverFailure(WorkbenchError, RuntimeError):
    """A numerical solver did not return an optimal solution (the message gives its status)."""


class InfeasibleError(SolverFailure):
    """A programme's constraints cannot hold together (the message names the constraint families)."""


class WorkbenchWarning(UserWarning):
    """Base class of the workbench's warnings (turned into errors in the test suite)."""


class LearningDivergenceWarning(WorkbenchWarning):
    """The learning iteration diverged (overflow or NaN); the history stops before that trial."""


class InaccurateSolutionWarning(WorkbenchWarning):
    """A solver returned a solution it flags as inaccurate, or a result is ill-conditioned."""
