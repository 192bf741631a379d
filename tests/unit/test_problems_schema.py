"""The problem loader: every shipped file parses into its typed view, and a table of bad files is
refused, each with one line per fault that names the file, the table and the field, what was
expected and what was found. The JSON Schema (``workbench schema``) and the README's table of design
kinds are what the registry generates today (so neither can go stale), and the schema accepts every
shipped file and refuses bad ones (checked by ``jsonschema``, a second validator)."""

from __future__ import annotations

import json
import re
import textwrap
import tomllib

import pytest

from workbench.cli import main
from workbench.operators import registry
from workbench.problems import (
    PARAMETER_ALIASES,
    PROBLEMS_DIR,
    ProblemError,
    design_kinds,
    design_kinds_markdown,
    json_schema,
    known_problems,
    load_problem,
    parse_problem,
    validate_schema,
)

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


def test_the_good_file_loads_into_its_typed_view(tmp_path):
    prob = load_problem(write(tmp_path, GOOD))
    assert prob.name == "mine" and prob.get("design")[0]["p"] == 5.0  # the raw view, kept
    spec = prob.spec
    assert spec.plant.num == (20.0,) and spec.plant.den == (1.0, 12.0, 20.0) and spec.plant.dt is None
    assert spec.sampling.T == 0.01 and spec.trial.duration == 1.0 and spec.trial.n_trials == 5
    assert spec.reference.kind == "polynomial" and spec.reference.coefficients == (1.0, 0.0)
    (d,) = spec.designs
    # the file's p is PType's constructor parameter gain (the one alias table)
    assert PARAMETER_ALIASES["PType"]["gain"] == "p"
    assert (d.name, d.kind, d.params) == ("P", "PType", {"gain": 5.0})
    with pytest.raises(Exception, match="frozen"):
        spec.trial.duration = 2.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        spec.sources["plant"] = "changed"  # type: ignore[index]


@pytest.mark.parametrize("name", known_problems())
def test_every_shipped_problem_loads_and_its_typed_view_equals_its_file(name):
    prob = load_problem(name)
    assert prob.spec.as_data() == prob.data == tomllib.loads((PROBLEMS_DIR / f"{name}.toml").read_text())
    assert set(prob.spec.extensions) == set(prob.data["problem"].get("extensions", []))
    assert {k: (e.value, e.tol, e.source) for k, e in prob.expected.items()} == {
        k: (v["value"], v.get("tol", 0.0), v["source"]) for k, v in prob.data.get("expected", {}).items()}


def test_the_shipped_problems_are_all_there():
    assert {"kim_bien", "suzuki_joint", "noilc", "suzuki_arm", "example_servo", "wang_chen_nmp2"} <= set(known_problems())


# (replace this, by this, the message must match: table, field, what was expected, what was found)
BAD = [
    ("duration = 1.0", "duration = -1.0", r"\[trial\] duration: expected a positive number; found -1\.0 \(float\)"),
    ("duration = 1.0", 'duration = "long"', r"\[trial\] duration: expected a positive number; found 'long' \(str\)"),
    ("n_trials = 5", "n_trials = 2.5", r"\[trial\] n_trials: expected a positive integer; found 2\.5 \(float\)"),
    ("n_trials = 5", "n_trials = true", r"\[trial\] n_trials: expected a positive integer; found True \(bool\)"),
    ("n_trials = 5", "n_trails = 5", r"\[trial\]: unknown key 'n_trails'; expected one of \['N', 'duration', 'grid',"),
    ('kind = "polynomial"', 'kind = "spline"',
     r"\[reference\] kind: expected one of 'polynomial', 'sinusoid', 'step'; found 'spline'"),
    ("coefficients = [1.0, 0.0]", "coefficients = []", r"\[reference\] coefficients: expected a non-empty list"),
    ("[sampling]", "[sampler]", r"unknown table \[sampler\]; .*declare a study-specific table in \[problem\] extensions"),
    ("T = 0.01", "T = [0.01, -0.002]",
     r"\[sampling\] T: expected a positive number or a list of positive numbers; found \[0\.01, -0\.002\]"),
    # the designs: kinds and parameters from the registry
    ('kind = "PType"', 'kind = "Ptype"', r"\[\[design\]\] 'P' \(Ptype\) kind: unknown kind 'Ptype' \(str\);"
                                         r" the registered kinds are .*NormOptimal.*PType"),
    ('kind = "PType"\n', "", r"\[\[design\]\] 'P' kind: missing; the registered kinds are"),
    ("p = 5.0", "gain = 5.0", r"\[\[design\]\] 'P' \(PType\): unknown key 'gain' for a PType; expected one of"
                              r" \['kind', 'name', 'p', 'q_filter'\]"),
    # a TypedDict parameter is an inline table: its keys and values checked, the law's own checks at load
    ("p = 5.0", "p = 5.0\nq_filter = {cutoff = 20.0, ordr = 2}",
     r"\[\[design\]\] 'P' \(PType\) q_filter: order missing, unknown key 'ordr'; expected an inline table"
     r" \{cutoff, order, zero_phase \(optional\)\}"),
    ("p = 5.0", "p = 5.0\nq_filter = 3.0", r"\[\[design\]\] 'P' \(PType\) q_filter: expected an inline table .*; found 3\.0"),
    ("p = 5.0", "p = 5.0\nq_filter = {cutoff = -20.0, order = 2}", r"PType: q_filter cutoff \(Hz\) must be > 0; got -20\.0"),
    # the plants the design is verified on, and the controller
    ("[sampling]", "[true_plant]\ndt = 0.01\n\n[sampling]",
     r"\[true_plant\] needs A, B, C \(state space\) or num, den \(transfer function\); found \['dt'\]"),
    ("[sampling]", "[true_plant]\nnum = [30.0]\nden = [1.0, 12.0, 20.0]\n\n[sampling]",
     r"\[sources\]: every number needs its source.*missing for: true_plant\.num, true_plant\.den$"),
    ("[sampling]", '[[plant_set]]\nnum = [30.0]\nden = [1.0, 12.0, 20.0]\n\n[sampling]',
     r"\[\[plant_set\]\] #1 name: missing; expected a non-empty string"),
    ('"design" = "assumed"', '"design" = "assumed"\n"plant_set" = "assumed"\n\n[[plant_set]]\nname = "heavy"\n'
                             'num = [[30.0], [1.0]]\nden = [1.0, 12.0, 20.0]',
     r"\[\[plant_set\]\] 'heavy': has 1 input\(s\) and 2 output\(s\); the model \[plant\] has 1 and 1"),
    ("[sampling]", '[[plant_set]]\nname = "a"\nnum = [30.0]\nden = [1.0, 12.0, 20.0]\nfoo = 1\n\n[sampling]',
     r"\[\[plant_set\]\] 'a': unknown key 'foo'; expected one of \['den', 'dt', 'name', 'num'\]"),
    ("[sampling]", '[controller]\nkind = "PI"\nkp = 1.0\n\n[sampling]',
     r"\[controller\] kind: expected 'PID' \(or no kind: num, den or A, B, C\); found 'PI' \(str\)"),
    ("[sampling]", '[controller]\nkind = "PID"\nkp = 1.0\nlearn_at = "output"\n\n[sampling]',
     r"\[controller\] learn_at: expected one of 'input', 'reference'; found 'output' \(str\)"),
    ("[sampling]", '[controller]\nkp = 1.0\n\n[sampling]', r'\[controller\] needs num, den or A, B, C .*or kind = "PID"'),
    ("[sampling]", '[controller]\nkind = "PID"\nkp = 1.0\n\n[sampling]',
     r"\[sources\]: every number needs its source.*missing for: controller\.kp$"),
    ('kind = "PType"\np = 5.0', 'kind = "NormOptimal"\nRr = 1.0',
     r"\[\[design\]\] 'P' \(NormOptimal\): unknown key 'Rr' for a NormOptimal; expected one of \[.*'R'"),
    ("p = 5.0", 'p = "five"', r"\[\[design\]\] 'P' \(PType\) p: expected a finite number.*; found 'five' \(str\)"),
    ("p = 5.0", "p = true", r"\[\[design\]\] 'P' \(PType\) p: expected a finite number.*; found True \(bool\)"),
    ('kind = "PType"\np = 5.0', 'kind = "KimBien"\ngamma = 0.5\ntime = "sampled"',
     r"\[\[design\]\] 'P' \(KimBien\) time: expected one of 'discrete', 'continuous'; found 'sampled' \(str\)"),
    ('kind = "PType"\np = 5.0', 'kind = "KimBien"\nlam = 0.5', r"\[\[design\]\] 'P' \(KimBien\) gamma: missing"),
    ('kind = "PType"\np = 5.0', 'kind = "NormOptimal"\nR = -1.0',  # the law's own constructor check
     r"\[\[design\]\] 'P' \(NormOptimal\): NormOptimal: R must be >= 0"),
    ('[[design]]\nname = "P"', '[[design]]\nname = "P"\nkind = "PType"\np = 1.0\n\n[[design]]\nname = "P"',
     r"\[\[design\]\] 'P' name: used 2 times; design names must be unique"),
    # non-finite numbers, anywhere
    ("den = [1.0, 12.0, 20.0]", "den = [1.0, nan, 20.0]",
     r"\[plant\] den: expected a non-empty list of finite numbers; found \[1\.0, nan, 20\.0\]"),
    ("p = 5.0", "p = inf", r"\[\[design\]\] 'P' \(PType\) p: expected a finite number.*; found inf \(float\)"),
    ("den = [1.0, 12.0, 20.0]", "", r"\[plant\] den: missing; expected a non-empty list of finite numbers"),
    ("num = [20.0]\nden = [1.0, 12.0, 20.0]", "dt = 0.01",
     r"\[plant\] needs A, B, C \(state space\) or num, den \(transfer function\); found \['dt'\]"),
    ("den = [1.0, 12.0, 20.0]", "den = [1.0, -1.0, -20.0]", r"unstable"),
    # every number needs its source, [[design]] numbers included
    ('"trial" = "assumed"', "", r"\[sources\]: every number needs its source.*missing for: trial\.duration, trial\.n_trials"),
    ('"design" = "assumed"', "", r"\[sources\]: every number needs its source.*missing for: design\.P\.p$"),
    ('"design" = "assumed"', '"design" = 3', r"\[sources\] 'design': expected a non-empty string .*; found 3 \(int\)"),
    ('name = "mine"', "name = 3", r"\[problem\] name: expected a non-empty string; found 3 \(int\)"),
    ('title = "My plant"', 'title = "My plant"\nextensions = ["plant"]', r"\[problem\] extensions: \['plant'\] are standard"),
    # TOML syntax errors, with their line
    ("duration = 1.0", "duration = 1.0 2", r"not valid TOML: .*\(at line 14, column 16\)"),
    ("n_trials = 5", "n_trials = 5\n[trial]", r"not valid TOML: .*\(at line 16,"),
]


@pytest.mark.parametrize("old, new, message", BAD, ids=[f"{i}:{b[2][:30]}" for i, b in enumerate(BAD)])
def test_bad_files_are_refused_with_a_message_naming_the_field(tmp_path, old, new, message):
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ProblemError) as info:
        prob = load_problem(path)
        # some faults show only when the designs are built (the sampled plant's stability)
        from workbench.designs import design_cases

        design_cases(prob)
    text = str(info.value)
    lines = text.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: "), text  # one fault, one line, the file first
    assert re.search(message, text), text


def test_one_line_per_fault(tmp_path):
    text = GOOD.replace("duration = 1.0", "duration = 0.0").replace("p = 5.0", 'p = "x"').replace(
        'kind = "polynomial"', 'kind = "ramp"')
    path = write(tmp_path, text)
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    lines = str(info.value).splitlines()
    assert len(lines) == 3 and all(line.startswith(f"{path}: ") for line in lines)
    assert [re.search(r": (\[\S+\]) ", line).group(1) for line in lines] == ["[trial]", "[reference]", "[[design]]"]


def test_unknown_kind_lists_the_registered_kinds(tmp_path):
    from workbench.problems import design_model

    path = write(tmp_path, GOOD.replace('kind = "PType"', 'kind = "Nope"'))
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    listed = str(info.value).split("the registered kinds are ")[1].split(", ")
    registered = [k for k, _ in registry.all_operators()]
    assert listed == design_kinds() and set(listed) <= set(registered)
    assert {"PType", "DType", "PDType", "KimBien", "NormOptimal", "ModelInverse", "OptimalFilter", "Filter"} <= set(listed)
    for kind in set(registered) - set(listed):  # left out only when the law needs what a file cannot hold
        with pytest.raises(ProblemError, match="code-only"):
            design_model(kind)


@pytest.mark.parametrize("source", ['"design.P.p" = "paper, eq. (1)"', '"design.P" = "paper, eq. (1)"',
                                    '"design" = "paper, eq. (1)"'])
def test_a_design_number_is_sourced_by_its_field_its_design_or_the_table(tmp_path, source):
    prob = load_problem(write(tmp_path, GOOD.replace('"design" = "assumed"', source)))
    assert prob.source("design.P.p") == "paper, eq. (1)"


def test_study_tables_must_be_declared_and_hold_toml_values(tmp_path):
    declared = GOOD.replace('title = "My plant"', 'title = "My plant"\nextensions = ["motor"]')
    text = declared.replace('"plant" = "assumed"', '"plant" = "assumed"\n"motor" = "Table 2"')
    ok = load_problem(write(tmp_path, text + '\n[motor]\nJm = 4.6e-5\nlabel = "link 1"\ngains = [[1.0, 2.0]]\n'))
    assert dict(ok.spec.extensions["motor"]) == {"Jm": 4.6e-5, "label": "link 1", "gains": ((1.0, 2.0),)}
    for body, message in [("Jm = nan", r"\[motor\] Jm: expected a finite number, a string, a boolean or a list of them;"
                                       r" found nan \(float\)"),
                          ("sub = {a = 1.0}", r"\[motor\] sub: expected a finite number.*; found \{'a': 1\.0\} \(dict\)")]:
        with pytest.raises(ProblemError, match=message):
            load_problem(write(tmp_path, text + f"\n[motor]\n{body}\n"))
    with pytest.raises(ProblemError, match=r"unknown table \[gear\].*\(declared: \['motor'\]\)"):
        load_problem(write(tmp_path, text + "\n[gear]\nN = 80.0\n"))
    with pytest.raises(ProblemError, match=r"missing for: motor\.Jm"):
        load_problem(write(tmp_path, declared + "\n[motor]\nJm = 4.6e-5\n"))


def test_expected_entries_are_typed(tmp_path):
    good = GOOD.replace("[sources]", '[expected]\n"P.converges" = { value = 1.0, tol = 0.0, source = "theory" }\n\n[sources]')
    prob = load_problem(write(tmp_path, good))
    assert prob.expected["P.converges"].check(1.0) and not prob.expected["P.converges"].check(0.5)
    for entry, message in [('{ value = 1.0, tol = -1.0, source = "x" }',
                            r"\[expected\] 'P\.converges' tol: expected a number >= 0"),
                           ('{ value = nan, source = "x" }', r"\[expected\] 'P\.converges' value: expected a finite number"),
                           ("{ value = 1.0 }", r"\[expected\] 'P\.converges' source: missing"),
                           ('{ value = 1.0, source = "x", weight = 2 }', r"\[expected\] 'P\.converges': unknown key 'weight'")]:
        with pytest.raises(ProblemError, match=message):
            load_problem(write(tmp_path, good.replace('{ value = 1.0, tol = 0.0, source = "theory" }', entry)))


def test_validate_schema_and_parse_problem_take_data(tmp_path):
    data = tomllib.loads(GOOD)
    validate_schema(tmp_path / "x.toml", data)
    assert parse_problem(tmp_path / "x.toml", data).spec.design[0].params == {"gain": 5.0}
    data["trial"]["duration"] = -1.0
    with pytest.raises(ProblemError, match=r"x\.toml: \[trial\] duration: expected a positive number"):
        validate_schema(tmp_path / "x.toml", data)


def test_the_old_schema_tables_are_derived_from_the_typed_schema():
    from workbench.problems import DESIGNS, TABLES

    check, what = DESIGNS["PType"]["p"]
    assert check(5.0) and check(5) and not check("five") and not check(True) and not check(float("nan"))
    assert "number" in what
    check, _ = TABLES["trial"]["duration"]
    assert check(1.0) and not check(-1.0) and not check(0)
    assert set(DESIGNS) == set(design_kinds())


def test_not_toml_and_unknown_names():
    with pytest.raises(ProblemError, match="known problems: .*kim_bien"):
        load_problem("no_such_problem")


# ---------------------------------------------------------------------------- the generated schema
def test_schema_json_is_what_workbench_schema_prints(capsys):
    assert main(["schema"]) == 0
    printed = capsys.readouterr().out
    assert json.loads(printed) == json_schema()
    shipped = (PROBLEMS_DIR / "schema.json").read_text()
    assert shipped == printed, "problems/schema.json is stale: regenerate it with `workbench schema > problems/schema.json`"


def test_schema_design_entries_are_discriminated_on_kind():
    items = json_schema()["properties"]["design"]["items"]
    assert items["discriminator"]["propertyName"] == "kind"
    assert sorted(items["discriminator"]["mapping"]) == design_kinds()
    ptype = json_schema()["$defs"]["PTypeDesign"]
    assert set(ptype["properties"]) == {"name", "kind", "p", "q_filter"} and ptype["additionalProperties"] is False
    assert ptype["properties"]["p"]["default"] == 1.0  # PType(gain=1.0)'s default, from the signature
    # q_filter: LearningFilter | QFilterSpec | None keeps the TypedDict of TOML types, an inline table
    (table,) = [json_schema()["$defs"][b["$ref"].rsplit("/", 1)[1]] for b in ptype["properties"]["q_filter"]["anyOf"]
                if "$ref" in b]
    assert table["type"] == "object" and table["additionalProperties"] is False
    assert set(table["properties"]) == {"cutoff", "order", "zero_phase"} and sorted(table["required"]) == ["cutoff", "order"]


def test_the_verification_plants_and_the_controller_are_in_the_schema():
    props = json_schema()["properties"]
    assert {"true_plant", "plant_set", "controller"} <= set(props)
    assert props["plant_set"]["type"] == "array"


def test_readme_design_table_is_what_the_registry_generates(capsys):
    readme = (PROBLEMS_DIR / "README.md").read_text()
    m = re.search(r"<!-- design-kinds: generated .*? -->\n(.*?)<!-- design-kinds: end -->", readme, re.S)
    assert m, "problems/README.md lost its generated design-kinds block"
    assert main(["schema", "--markdown"]) == 0
    printed = capsys.readouterr().out
    assert printed == design_kinds_markdown()
    assert m.group(1) == printed, "README's design-kinds table is stale: paste `workbench schema --markdown`"
    for kind in design_kinds():
        assert f"| `{kind}` |" in printed


def test_the_json_schema_accepts_every_shipped_problem_and_refuses_bad_ones():
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((PROBLEMS_DIR / "schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    for name in known_problems():
        data = tomllib.loads((PROBLEMS_DIR / f"{name}.toml").read_text())
        assert not list(validator.iter_errors(data)), name
    good = tomllib.loads(GOOD)
    assert not list(validator.iter_errors(good))
    for old, new in [("p = 5.0", 'p = "five"'), ('kind = "PType"', 'kind = "Ptype"'), ("p = 5.0", "gain = 5.0"),
                     ("duration = 1.0", "duration = -1.0"), ('kind = "polynomial"', 'kind = "spline"'),
                     ("n_trials = 5", "n_trails = 5")]:
        bad = tomllib.loads(GOOD.replace(old, new, 1))
        assert list(validator.iter_errors(bad)), (old, new)


def test_write_schema_files_regenerates_stale_files(tmp_path):
    """``workbench schema --write`` (``make schema``): a stale schema and README table are rewritten to
    exactly what the registry generates; the prose around the table is kept."""
    import shutil

    from workbench.problems import json_schema_text, write_schema_files

    for name in ("README.md", "schema.json"):
        shutil.copy(PROBLEMS_DIR / name, tmp_path / name)
    (tmp_path / "schema.json").write_text("{}\n")
    readme = (tmp_path / "README.md").read_text()
    stale = re.sub(r"(<!-- design-kinds: generated .*? -->\n).*?(<!-- design-kinds: end -->)", r"\1| stale |\n\2",
                   readme, flags=re.S)
    (tmp_path / "README.md").write_text(stale)
    written = write_schema_files(tmp_path)
    assert sorted(p.name for p in written) == ["README.md", "schema.json"]
    assert (tmp_path / "schema.json").read_text() == json_schema_text()
    assert (tmp_path / "README.md").read_text() == readme  # the shipped README is current
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporaries
