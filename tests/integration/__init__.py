"""Tests of the workbench as a built and installed package (the wheel), run outside the clone."""
