"""Shared settings: hypothesis profiles that keep the default run fast."""

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "default", max_examples=40, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("thorough", max_examples=400, deadline=None)  # random: for exploration
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
