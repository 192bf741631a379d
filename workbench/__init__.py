"""ILC design workbench: design learning operators, prove convergence, verify in simulation.

API map
=======

Plants and trials
-----------------
Plant                 LTI plant in state space, continuous or sampled (``plants``)
PlantZeros            per-output and invariant zeros
as_plant              a Plant from a python-control StateSpace / TransferFunction (every entry point uses it)
MeasuredFRF, load_frf  a plant known by measured FRF data (CSV/NPZ, with an uncertainty disc) (``frf``)
ClosedLoop            a plant under feedback, learning at its input or its reference (``loops``)
PID                   a PID controller with filtered derivative, continuous or Tustin-sampled
lift                  one trial as ``y = G u + d`` -> LiftedSystem (``lifted``)
LiftedSystem          the lifted trial: ``G``, ``d``, ``apply``, ``apply_adjoint``, ``response``

Learning operators (``operators``)
----------------------------------
LearningFilter        a linear time-invariant, possibly non-causal, learning filter H(z)
PType, DType, PDType, Arimoto
                      Arimoto-type laws on the last trial's error
KimBien               Kim and Bien's law over two past trials (eq. (5) continuous, (21) discrete)
NormOptimal           norm-optimal ILC: a convex programme per trial (cvxpy + clarabel) with input,
                      rate, output and linear constraints; closed form or banded solve without them
ModelInverse          the lifted model inverse, regularised / constrained as a least-squares programme
OptimalFilter         an FIR learning filter minimising Suzuki's criterion (an SOCP over a frequency grid)
FRFFilter, optimal_frf_filter
                      L (and a zero-phase Q) from measured FRF data alone, robust over its discs
PointToPoint          point-to-point ILC: chosen samples/windows reach targets, least input energy, bounds
BasisFunctionILC      feedforward Psi(r) theta from basis functions of the reference; extrapolates to a new task
Gradient, ModelFree   gradient ILC u + step G^T e: G^T e from the model, or measured on the plant
QFilterSpec           a robustness filter {cutoff, order, zero_phase}: every law's q_filter, u = Q(u + du)
Bounds, InputBounds   elementwise bounds for the programmes (``convex``)

Stability (``stability``)
-------------------------
learning_criterion    Suzuki et al.'s sup |1 - H G| < 1, exact (H-infinity) or on a grid
lifted_criteria       spectral radius and induced norm of the lifted trial-to-trial map
q_floor               the limit error of a law with a Q-filter (nonzero when Q != 1)
kim_bien_conditions   Kim and Bien's ||I - Gamma C B|| < 1 and the two-trial recursion
Verdict, MARGIN       converges | marginal | fails, within MARGIN of 1 (``verdict``), with the reason
robust_criterion      the worst case over a model set (members, FRF discs, a ParametricPlantSet box) (``robust``)

Running trials (``simulation``)
-------------------------------
run_trials            the learning loop with disturbances, noise and divergence detection
History               what happened: inputs, outputs, errors, max |u|, plant runs, which plant ran
plots                 figures (matplotlib Figures): error norms, tracking, inputs, |Q(1 - HG)|, Nyquist

Nonminimum-phase plants and identification
------------------------------------------
inversion.stable_inverse            Chen-Paden stable inversion (pre- and post-actuation); also sampled
identification.estimate_chain       Wang and Chen's filtered least squares; output map, Markov parameters
operators.StableInverseLaw          the sampled stable inverse as a learning law
simulation.adaptive_learning        Wang and Chen's loop with adaptive backstepping (``simulation.feedback``)

The nonlinear arm
-----------------
NonlinearPlant                      your own nonlinear plant (casadi): sampled by ZOH, trials, linearisations
NonlinearTrial                      one trial of it: response(u, w), jacobians, linearised() (``nonlinear``)
simulation.TwoLinkArm               Tables 1 and 2 in casadi: servo step, whole trials, kinematics
simulation.learn_on_arm             per-joint laws on the arm; ``GaussNewtonILC`` (linearised per trial)

Problems, designs, reports and the command line
-----------------------------------------------
designs                   build, check and run the [[design]] entries of a problem file
cli                       ``workbench list | check | run | step | report | sweep | schema``
sweeps.sweep              a sweep on a local pool or a Dask cluster
problems.load_problem     a problem file (TOML) with the source of every value
reporting.Report          report.md, figures and numbers.json with solver versions
"""

from typing import TYPE_CHECKING

from ._lazy import attach as _attach
from ._version import __version__ as __version__

# Every public name and the submodule that defines it ("" for a submodule itself). Nothing is
# imported here: a name's module loads when the name is first used (PEP 562, ``_lazy``), so
# ``import workbench`` does not pull in casadi, cvxpy, scipy.signal, matplotlib or python-control.
_LAZY = {
    # submodules
    "convex": "", "exceptions": "", "operators": "", "plots": "", "signals": "", "stability": "", "verdict": "",
    "Verdict": "verdict", "MARGIN": "verdict", "InputGrowthWarning": "exceptions",
    # plants and trials
    "Plant": "plants", "PlantZeros": "plants", "as_plant": "plants",
    "MeasuredFRF": "frf", "load_frf": "frf",
    "ClosedLoop": "loops", "PID": "loops",
    "LiftedSystem": "lifted", "lift": "lifted", "unvec": "lifted", "vec": "lifted",
    "NonlinearPlant": "nonlinear", "NonlinearTrial": "nonlinear",
    "LearningFilter": "filters", "QFilterSpec": "filters",
    "Gradient": "operators", "ModelFree": "operators",
    # learning operators and their programmes
    "Arimoto": "operators", "DType": "operators", "KimBien": "operators", "LearningOperator": "operators",
    "ModelInverse": "operators", "NormOptimal": "operators", "OptimalFilter": "operators",
    "PDType": "operators", "PType": "operators",
    "PointToPoint": "operators",
    "FRFFilter": "operators", "optimal_frf_filter": "operators",
    "BasisFunctionILC": "operators",
    "BezoutOperator": "operators", "FilterOperator": "operators", "OperatorTags": "operators",
    "OptimalBezoutOperator": "operators", "PositionInverse": "operators", "PseudoInverseOperator": "operators",
    "all_operators": "operators", "register": "operators",
    "Bounds": "convex", "InputBounds": "convex", "KKTCertificate": "convex",
    # stability and trials
    "kim_bien_conditions": "stability", "learning_criterion": "stability", "lifted_criteria": "stability",
    "q_floor": "stability",
    "robust_criterion": "robust", "RobustCertificate": "robust", "ParametricPlantSet": "robust",
    "History": "simulation", "run_trials": "simulation",
    # errors and warnings
    "DimensionError": "exceptions", "ImproperError": "exceptions", "InaccurateSolutionWarning": "exceptions",
    "InfeasibleError": "exceptions", "LearningDivergenceWarning": "exceptions", "NonFiniteError": "exceptions",
    "NotDesignedError": "exceptions", "SolverFailure": "exceptions", "TimeDomainError": "exceptions",
    "UnstableSystemError": "exceptions", "WorkbenchError": "exceptions", "WorkbenchWarning": "exceptions",
    # resource limits
    "LimitError": "exceptions", "MemoryBudgetError": "exceptions",
    "get_memory_budget": "_limits", "set_memory_budget": "_limits",
}

__getattr__, __dir__ = _attach(__name__, _LAZY)

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
    from . import convex, exceptions, operators, plots, signals, stability, verdict
    from ._limits import get_memory_budget, set_memory_budget
    from .convex import Bounds, InputBounds, KKTCertificate
    from .exceptions import (
        DimensionError,
        ImproperError,
        InaccurateSolutionWarning,
        InfeasibleError,
        InputGrowthWarning,
        LearningDivergenceWarning,
        LimitError,
        MemoryBudgetError,
        NonFiniteError,
        NotDesignedError,
        SolverFailure,
        TimeDomainError,
        UnstableSystemError,
        WorkbenchError,
        WorkbenchWarning,
    )
    from .filters import LearningFilter, QFilterSpec
    from .frf import MeasuredFRF, load_frf
    from .lifted import LiftedSystem, lift, unvec, vec
    from .loops import PID, ClosedLoop
    from .nonlinear import NonlinearPlant, NonlinearTrial
    from .operators import (
        Arimoto,
        BasisFunctionILC,
        BezoutOperator,
        DType,
        FilterOperator,
        FRFFilter,
        Gradient,
        KimBien,
        LearningOperator,
        ModelFree,
        ModelInverse,
        NormOptimal,
        OperatorTags,
        OptimalBezoutOperator,
        OptimalFilter,
        PDType,
        PointToPoint,
        PositionInverse,
        PseudoInverseOperator,
        PType,
        all_operators,
        optimal_frf_filter,
        register,
    )
    from .plants import Plant, PlantZeros, as_plant
    from .robust import ParametricPlantSet, RobustCertificate, robust_criterion
    from .simulation import History, run_trials
    from .stability import kim_bien_conditions, learning_criterion, lifted_criteria, q_floor
    from .verdict import MARGIN, Verdict

__all__ = [
    "MARGIN", "Verdict", "InputGrowthWarning", "plots", "verdict",
    "NonlinearPlant", "NonlinearTrial",
    "ClosedLoop", "PID", "as_plant",
    "MeasuredFRF", "load_frf",
    "ParametricPlantSet", "RobustCertificate", "robust_criterion",
    "Gradient", "ModelFree", "QFilterSpec", "q_floor",
    "BezoutOperator", "FilterOperator", "OperatorTags", "OptimalBezoutOperator", "PositionInverse",
    "PseudoInverseOperator", "all_operators", "register",
    "PointToPoint",
    "BasisFunctionILC",
    "FRFFilter", "optimal_frf_filter",
    "Arimoto", "Bounds", "DType", "DimensionError", "History", "ImproperError", "InaccurateSolutionWarning", "InfeasibleError",
    "InputBounds", "KKTCertificate", "KimBien", "LearningDivergenceWarning", "LearningFilter",
    "LearningOperator", "LiftedSystem", "ModelInverse", "NonFiniteError", "NormOptimal", "OptimalFilter", "NotDesignedError",
    "PDType", "PType", "Plant", "PlantZeros", "SolverFailure", "TimeDomainError", "UnstableSystemError",
    "WorkbenchError", "WorkbenchWarning", "convex", "exceptions", "kim_bien_conditions", "learning_criterion",
    "lift", "lifted_criteria", "operators", "run_trials", "signals", "stability", "unvec", "vec",
    "LimitError", "MemoryBudgetError", "get_memory_budget", "set_memory_budget",
]
