"""Running trials: the learning loop on a linear plant (``trials``), the nonlinear two-link arm of
Suzuki et al. (``arm``) and learning on it (``arm_learning``), Wang and Chen's adaptive learning loop
(``adaptive``) with its adaptive backstepping feedback (``feedback``)."""

from .adaptive import AdaptiveSettings, TrialRecord, adaptive_learning, chain_plant
from .arm import ArmDivergenceError, ArmParameters, ArmTrial, Link, TwoLinkArm
from .arm_learning import ArmLearningHistory, ArmTask, GaussNewtonILC, circle_task, learn_on_arm
from .trials import History, run_trials

__all__ = [
    "AdaptiveSettings", "TrialRecord", "adaptive_learning", "chain_plant",
    "ArmDivergenceError", "ArmLearningHistory", "ArmParameters", "ArmTask", "ArmTrial", "GaussNewtonILC", "History",
    "Link", "TwoLinkArm", "circle_task", "learn_on_arm", "run_trials",
]
