"""Errors and warnings of the workbench: the ground floor that every module stands on.

Every exception and warning class of the workbench lives here (the modules that raise them re-export
them under their old names). Every error names the object and the parameter, what was expected and
what came, so that a user's script fails with a message that can be acted on.

The families, and the builtin each also is (so ``except ValueError`` keeps working, as with
python-control's ``ControlArgument``):

==========================  ==============================  =====================================
class                       builtin                         what is wrong
==========================  ==============================  =====================================
ArgumentError               ValueError                      an argument's value (base of the next)
  DimensionError            ValueError                      a shape or a size
  NonFiniteError            ValueError                      NaN or infinity where finite is needed
  OutOfRangeError           ValueError                      a number outside its allowed range
  ChoiceError               ValueError                      a string option not among the choices
  ImproperError             ValueError                      more zeros than poles
  TimeDomainError           ValueError                      continuous vs discrete, or periods
  UnstableSystemError       ValueError                      unstable where stable is needed
  ProblemError              ValueError                      a malformed problem file
  UnsafePathError           ValueError                      an output path leaving its root
ArgumentTypeError           TypeError                       an argument of the wrong type
NotDesignedError            RuntimeError                    an operator used before ``design``
CapabilityError             TypeError                       asked for what an operator's tags deny
SolverFailure               RuntimeError                    a solver without an optimum
  InfeasibleError                                           constraints that cannot hold together
==========================  ==============================  =====================================
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ArgumentError", "ArgumentTypeError", "ArmDivergenceError", "BacksteppingDivergenceError", "CapabilityError",
    "ChoiceError",
    "ClusterError", "ConjugatePairError", "CoprimenessError", "DimensionError", "DistributedMissingError",
    "GainError", "IdentificationError", "ImproperError", "InaccurateSolutionWarning", "InfeasibleError",
    "InputGrowthWarning", "InversionError", "LimitError", "MemoryBudgetError", "NotASchedulerError",
    "NoWorkersError", "LearningDivergenceWarning", "NonFiniteError", "NotDesignedError", "OutOfRangeError",
    "ProblemError", "SamplingPeriodError", "SchedulerAddressError", "SchedulerUnreachableError", "SolverFailure",
    "TimeDomainError",
    "UnknownKindError", "UnreachableError", "UnsafePathError", "UnstableSystemError", "WorkbenchError",
    "WorkbenchWarning",
]


class WorkbenchError(Exception):
    """Base class of every error raised by the workbench."""


# ---------------------------------------------------------------------------- bad arguments
class ArgumentError(WorkbenchError, ValueError):
    """An argument has a value the function cannot take (the message names it, what was expected
    and what came). Base of the more specific argument errors below."""


class ArgumentTypeError(WorkbenchError, TypeError):
    """An argument has the wrong type (e.g. a Plant where a LiftedSystem is needed)."""


class DimensionError(ArgumentError):
    """An array has the wrong shape or size (the message gives the expected and received)."""


class NonFiniteError(ArgumentError):
    """An array holds NaN or infinity where finite numbers are required."""


class OutOfRangeError(ArgumentError):
    """A number lies outside its allowed range (a non-positive period, zero trials, a negative weight)."""


class SamplingPeriodError(OutOfRangeError):
    """A sampling period so small or so large against the plant's poles that the sampled model is
    numerically meaningless (``Plant.discretize`` states the rule: every pole maps to 1 or to 0 within
    rounding, or the hold overflows)."""


class ChoiceError(ArgumentError):
    """A string option is not one of the allowed choices (the message lists them)."""


class UnknownKindError(ChoiceError):
    """A learning-law kind is not in the operator registry (the message lists the registered kinds)."""


class ImproperError(ArgumentError):
    """A transfer function has more zeros than poles where a proper one is required."""


class TimeDomainError(ArgumentError):
    """A continuous-time object was given where a discrete one is required, or the reverse,
    or two discrete objects have different sampling periods."""


class UnstableSystemError(ArgumentError):
    """A system is unstable where the computation needs a stable one (e.g. an H-infinity norm)."""


class ProblemError(ArgumentError):
    """A problem file is malformed; the message names the file, the table and the field."""


class CoprimenessError(ArgumentError):
    """``g1`` and ``g2`` share a zero, so ``h1 g1 + h2 g2 = a`` cannot be solved for every ``a``.

    The message names the common zero(s); the attribute ``coprimeness`` holds the full
    :class:`~workbench.polynomials.Coprimeness` diagnosis (``None`` when a polynomial was identically zero).
    """

    def __init__(self, message: str, coprimeness: Any = None):
        super().__init__(message)
        self.coprimeness = coprimeness


class ConjugatePairError(ArgumentError):
    """Complex roots that do not come in conjugate pairs cannot make a real polynomial."""


class InversionError(ArgumentError):
    """A plant has no bounded stable inverse (a zero on the imaginary axis or the unit circle), or
    the inversion problem is malformed."""


class IdentificationError(ArgumentError):
    """The data do not determine the parameters: the regressor is rank deficient or ill-conditioned.

    ``condition`` is the condition number of the column-scaled regressor (``inf`` when rank deficient).
    """

    def __init__(self, message: str, condition: float):
        super().__init__(message)
        self.condition = condition


class GainError(ArgumentError):
    """A controller gain is outside its admissible set (``c_i <= 0``, ``Gamma`` not symmetric positive definite)."""


class UnreachableError(ArgumentError):
    """A Cartesian point lies outside the arm's workspace."""


# ---------------------------------------------------------------------------- state and numerics
class NotDesignedError(WorkbenchError, RuntimeError):
    """A learning operator was used before ``design()`` was called."""


class CapabilityError(WorkbenchError, TypeError):
    """An operator was asked for what its tags say it does not have (lifted matrices of a nonlinear
    law, the learning filter of a programme, ...); the message names the tag."""


class SolverFailure(WorkbenchError, RuntimeError):
    """A numerical solver did not return an optimal solution (the message gives its status)."""


class InfeasibleError(SolverFailure):
    """A programme's constraints cannot hold together (the message names the constraint families)."""


class ArmDivergenceError(WorkbenchError, RuntimeError):
    """The arm simulation produced non-finite states; ``sample`` is the first such sample index."""

    def __init__(self, message: str, sample: int, time: float):
        super().__init__(message)
        self.sample = sample
        self.time = time


class BacksteppingDivergenceError(WorkbenchError, RuntimeError):
    """The closed-loop simulation produced non-finite values; ``sample`` is the first such sample index."""

    def __init__(self, message: str, sample: int, time: float):
        super().__init__(message)
        self.sample = sample
        self.time = time


# ---------------------------------------------------------------------------- clusters
class ClusterError(WorkbenchError, RuntimeError):
    """A sweep could not run on the requested Dask cluster (the message names the scheduler)."""


class DistributedMissingError(ClusterError, ImportError):
    """``scheduler=`` was given but ``dask.distributed`` is not installed."""


class SchedulerAddressError(ClusterError, ArgumentError):
    """The scheduler address is malformed (unknown scheme, missing or invalid port)."""


class SchedulerUnreachableError(ClusterError, ConnectionError, ArgumentError):
    """The Dask scheduler did not answer at its address within ``sweeps.CONNECT_TIMEOUT`` seconds
    (bad input too, an ``ArgumentError``: the CLI exits 2)."""


class NotASchedulerError(SchedulerUnreachableError):
    """Something answers at the address but not as a Dask scheduler (an HTTP server, a port that
    accepts and stays silent): the handshake did not complete within ``sweeps.CONNECT_TIMEOUT`` seconds.
    Bad input (an ``ArgumentError``): the address points at the wrong service."""


class NoWorkersError(ClusterError, ArgumentError):
    """The Dask scheduler answered but no worker joined within ``sweeps.WORKER_TIMEOUT`` seconds
    (bad input too: the address names a cluster that cannot run the sweep)."""


# ---------------------------------------------------------------------------- resources
class MemoryBudgetError(WorkbenchError, MemoryError):
    """A dense operation would allocate more than the memory budget (``workbench.set_memory_budget``,
    ``WORKBENCH_MEMORY_BUDGET``); raised *before* allocating. The message gives the bytes needed, the
    budget, and what to do (the structured path ``apply``/``apply_adjoint``, a shorter trial, a larger budget)."""


class LimitError(OutOfRangeError):
    """A trial length or a trial count beyond the workbench's sane limits (``workbench._limits``;
    override with an argument or ``WORKBENCH_LIMITS``)."""


class UnsafePathError(ArgumentError):
    """An output path that could leave the report's output root (``workbench.reporting.resolve_output``):
    an absolute name, ``..``, ``.``, a separator, a reserved name (``index.html``, ``numbers.json``, ...)
    or a symbolic link on the way."""


# ---------------------------------------------------------------------------- warnings
class WorkbenchWarning(UserWarning):
    """Base class of the workbench's warnings (turned into errors in the test suite)."""


class LearningDivergenceWarning(WorkbenchWarning):
    """The learning iteration diverged (overflow or NaN); the history stops before that trial."""


class InaccurateSolutionWarning(WorkbenchWarning):
    """A solver returned a solution it flags as inaccurate, or a result is ill-conditioned."""


class InputGrowthWarning(WorkbenchWarning):
    """The learned input grows at the end of the trial (the rule is
    :func:`workbench.simulation.trials.input_growth`): typically a non-causal filter feeding on the last
    samples, or a transient that travels to the end of the trial and grows there from trial to trial."""
