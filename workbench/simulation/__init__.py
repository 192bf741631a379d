"""Running trials: the learning loop on a plant (linear here; the nonlinear arm elsewhere)."""

from .trials import History, run_trials

__all__ = ["History", "run_trials"]
