"""Running trials: the learning loop on a linear plant (``trials``), the nonlinear two-link arm of
Suzuki et al. (``arm``) and learning on it (``arm_learning``), Wang and Chen's adaptive learning loop
(``adaptive``) with its adaptive backstepping feedback (``feedback``)."""

from typing import TYPE_CHECKING

from .._lazy import attach as _attach

# Public name -> the submodule that defines it; each loads on first use (PEP 562, ``workbench._lazy``),
# so ``run_trials`` does not bring in casadi (``arm``, ``feedback``) with it.
_LAZY = {
    "AdaptiveSettings": "adaptive", "TrialRecord": "adaptive", "adaptive_learning": "adaptive", "chain_plant": "adaptive",
    "ArmDivergenceError": "arm", "ArmParameters": "arm", "ArmTrial": "arm", "Link": "arm", "TwoLinkArm": "arm",
    "ArmLearningHistory": "arm_learning", "ArmTask": "arm_learning", "GaussNewtonILC": "arm_learning",
    "circle_task": "arm_learning", "learn_on_arm": "arm_learning",
    "History": "trials", "run_trials": "trials",
}

__getattr__, __dir__ = _attach(__name__, _LAZY)

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
    from .adaptive import AdaptiveSettings, TrialRecord, adaptive_learning, chain_plant
    from .arm import ArmDivergenceError, ArmParameters, ArmTrial, Link, TwoLinkArm
    from .arm_learning import ArmLearningHistory, ArmTask, GaussNewtonILC, circle_task, learn_on_arm
    from .trials import History, run_trials

__all__ = [
    "AdaptiveSettings", "TrialRecord", "adaptive_learning", "chain_plant",
    "ArmDivergenceError", "ArmLearningHistory", "ArmParameters", "ArmTask", "ArmTrial", "GaussNewtonILC", "History",
    "Link", "TwoLinkArm", "circle_task", "learn_on_arm", "run_trials",
]
