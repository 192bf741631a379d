"""The problem loader against a table of bad files: each error names the file, the field, what was
expected and what was found."""

from __future__ import annotations

import textwrap

import pytest

from workbench.problems import ProblemError, known_problems, load_problem

GOOD = """
[problem]
name = "mine"
title = "My plant"

[plant]
num = [20.0]
den = [1.0, 12.0, 20.0]

[sampling]
T = 0.01

[trial]
duration = 1.0
n_trials = 5

[reference]
kind = "polynomial"
coefficients = [1.0, 0.0]

[[design]]
name = "P"
kind = "PType"
p = 5.0

[sources]
"plant" = "assumed"
"sampling" = "assumed"
"trial" = "assumed"
"reference" = "assumed"
"design" = "assumed"
"""


def write(tmp_path, text: str):
    p = tmp_path / "mine.toml"
    p.write_text(textwrap.dedent(text))
    return p


def test_the_good_file_loads(tmp_path):
    prob = load_problem(write(tmp_path, GOOD))
    assert prob.name == "mine" and prob.get("design")[0]["p"] == 5.0


BAD = [
    # (replace this, by this, the message must match)
    ("duration = 1.0", "duration = -1.0", r"trial\.duration must be a positive number \(s\); found -1\.0 \(float\)"),
    ("duration = 1.0", 'duration = "long"', r"trial\.duration must be a positive number.*found 'long' \(str\)"),
    ("n_trials = 5", "n_trials = 2.5", r"trial\.n_trials must be a positive integer; found 2\.5"),
    ("n_trials = 5", "n_trails = 5", r"unknown key trial\.n_trails; expected one of"),
    ('kind = "polynomial"', 'kind = "spline"', r"reference\.kind must be 'polynomial', 'sinusoid' or 'step'"),
    ("[sampling]", "[sampler]", r"unknown table \[sampler\]"),
    ("T = 0.01", "T = [0.01, -0.002]", r"sampling\.T must be a positive number or a list"),
    ('kind = "PType"', 'kind = "Ptype"', r"design\[0\] 'P': unknown kind 'Ptype'; expected one of"),
    ("p = 5.0", "gain = 5.0", r"design\[0\] 'P': unknown key 'gain' for a PType"),
    ("p = 5.0", 'p = "five"', r"design\[0\] 'P'\.p must be a number; found 'five'"),
    ("p = 5.0", "", r"design\[0\] 'P': a PType needs \['p'\]"),
    ("den = [1.0, 12.0, 20.0]", "", r"\[plant\] needs A, B, C \(state space\) or num, den"),
    ("den = [1.0, 12.0, 20.0]", "den = [1.0, -1.0, -20.0]", r"unstable"),
    ("den = [1.0, 12.0, 20.0]", "den = [1.0, nan, 20.0]", r"plant\.den holds a non-finite number|non-finite"),
    ('"trial" = "assumed"', "", r"every number needs its source.*trial\.duration"),
    ('name = "mine"', "name = 3", r"name must be a non-empty string"),
]


@pytest.mark.parametrize("old, new, message", BAD, ids=[b[2][:40] for b in BAD])
def test_bad_files_are_refused_with_a_message_naming_the_field(tmp_path, old, new, message):
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ProblemError, match=message) as info:
        prob = load_problem(path)
        # some faults show only when the designs are built (the sampled plant's stability)
        from workbench.designs import design_cases

        design_cases(prob)
    assert str(path) in str(info.value)


def test_not_toml_and_unknown_names():
    with pytest.raises(ProblemError, match="known problems: .*kim_bien"):
        load_problem("no_such_problem")


def test_every_shipped_problem_loads():
    names = known_problems()
    assert {"kim_bien", "suzuki_joint", "noilc", "suzuki_arm", "example_servo"} <= set(names)
    for n in names:
        load_problem(n)
