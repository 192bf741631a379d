r"""Problems are data: one TOML file per studied problem, every value with its source, parsed once.

A problem file holds the plant, the sampling, the trial, the reference, the learning designs and an
``[expected]`` table; a ``[sources]`` table gives, for every number in the file, where it comes from
(``"paper, eq. (21)"``, ``"Table 3"``, or ``"assumed: ..."``). :func:`load_problem` reads the file
once and validates it with pydantic v2 into typed, frozen objects (:class:`ProblemSpec`, reached as
``problem.spec``); a bad file raises :class:`ProblemError` with one line per fault, each naming the
file, the table and the field, what was expected and what was found. Nonlinear dynamics stay in
code; a file holds only their constants.

Layout (see ``problems/README.md``; the JSON Schema is :func:`json_schema`, ``workbench schema``)::

    [problem]     name, title, paper, report, extensions          -> ProblemMeta
    [plant]       A, B, C[, D][, dt]  or  num, den[, dt]           -> StateSpacePlant | TransferFunctionPlant (the model)
    [true_plant]  the same form as [plant]                         -> the plant the design is verified on
    [[plant_set]] name, and A, B, C[, D][, dt] or num, den[, dt]   -> PlantSetMember (a set to verify on)
    [controller]  num, den | A, B, C[, D] [, dt], or kind = "PID"   -> a feedback loop around every plant
                  with kp, ki, kd, tf [, dt]; learn_at, method        (workbench.ClosedLoop)
    [sampling]    T (a period or a list), sweep                    -> Sampling
    [trial]       duration or N, n_trials, grid                    -> Trial
    [measured]    frf, trials (data files beside the problem file), -> MeasuredData (Problem.measured_frf,
                  dt, structure, n | na, nb, delay                     Problem.identified_plant)
    [reference]   kind = "polynomial" | "sinusoid" | "step", ...   -> PolynomialReference | ...
    [[design]]    name, kind, the kind's parameters                -> DesignSpec (one subclass per kind)
    [expected]    key = {value = ..., tol = ..., source = "..."}   -> ExpectedSpec
    [sources]     "table.key" = "where it comes from"
    [<extension>] a study's own table, declared in [problem] extensions: numbers, strings, booleans, arrays

The ``[[design]]`` schema comes from the operator registry (:mod:`workbench.operators.registry`): one
branch per registered kind, discriminated on ``kind``, whose parameters are the constructor's
parameters with their type hints and defaults. From each annotation the members a TOML file can hold
are kept (bool, int, float, str, ``Literal``, None, sequences of those); a parameter with none is
code-only and not in the file. The few parameters that files write under another name than the
constructor's are in ONE table, :data:`PARAMETER_ALIASES`.

A parameter typed by a ``TypedDict`` of TOML types (a Q-filter's
:class:`~workbench.filters.QFilterSpec`, ``q_filter = {cutoff = 20.0, order = 2}``) is an inline table.

**Model and true plants.** ``[plant]`` is the model the laws are designed on; ``[true_plant]`` and the
members of ``[[plant_set]]`` are the plants the design is verified on (``workbench check`` reports every
criterion on each, and the worst case over the set; ``workbench run`` runs on the true plant). With a
``[controller]``, every one of them is the feedback loop :class:`workbench.ClosedLoop` of that plant and
the controller (learning at ``learn_at``, sampled by ``method``).

What is derived from a problem is derived here, once: :attr:`Problem.periods`,
:meth:`Problem.sampled_plant`, :meth:`Problem.verification_plants`, :meth:`Problem.trial_length`,
:meth:`Problem.reference_signal`, :attr:`Problem.n_trials`, :meth:`Problem.build_operator`.
"""

from __future__ import annotations

import inspect
import json
import math
import re
import tomllib
import types
import typing
from collections.abc import Iterator, Mapping, MutableSequence, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Union

import numpy as np
import typing_extensions
from annotated_types import Ge, Gt
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Strict,
    Tag,
    TypeAdapter,
    ValidationError,
    WrapSerializer,
    create_model,
)
from typing_extensions import TypeAliasType

from ._resources import problems_dir
from .exceptions import (
    ProblemError,  # noqa: F401 - re-exported
    WorkbenchError,
)
from .plants import Plant

__all__ = [
    "DEFAULT_N_TRIALS", "PARAMETER_ALIASES", "PROBLEMS_DIR", "DesignSpec", "Expected", "ExpectedSpec",
    "PIDController", "PlantSetMember", "StateSpaceController", "StateSpacePlantMember", "TransferFunctionController",
    "TransferFunctionPlantMember", "VerificationPlant",
    "MeasuredData", "PolynomialReference", "Problem", "ProblemError", "ProblemMeta", "ProblemSpec", "Sampling",
    "SinusoidReference", "StateSpacePlant", "StepReference", "TransferFunctionPlant", "Trial",
    "as_problem", "build_design", "design_kinds", "design_kinds_markdown", "design_model", "json_schema", "write_schema_files",
    "known_problems", "load_problem", "parse_problem", "validate_schema",
]

#: The folder of the problems shipped with the workbench: the repository's ``problems/`` in the clone,
#: the wheel's copy once installed (:func:`workbench._resources.problems_dir`).
PROBLEMS_DIR = problems_dir()

#: Trials run when ``[trial] n_trials`` is not given.
DEFAULT_N_TRIALS = 10

#: kind -> {constructor parameter: the key problem files write for it}. The one place where a file's
#: name for a parameter differs from the law's constructor: Arimoto's P-type and D-type gains are
#: ``p`` and ``d`` in the files (as in ``PDType``), ``gain`` in :class:`~workbench.operators.PType` and
#: :class:`~workbench.operators.DType`. A file writes the alias only (one name per parameter).
PARAMETER_ALIASES: Mapping[str, Mapping[str, str]] = types.MappingProxyType({
    "PType": types.MappingProxyType({"gain": "p"}),
    "DType": types.MappingProxyType({"gain": "d"}),
})

#: Constructor parameters that a design receives from its context rather than from the file (not in the
#: file schema): ``name`` gets the design's name (a learning filter's label), ``dt`` the sampling period.
_CONTEXT_PARAMETERS = frozenset({"name", "dt"})


# ---------------------------------------------------------------------------- TOML value types
@dataclass(frozen=True)
class _Says:
    """What a type expects, in words (singular, plural), for the error messages."""

    one: str
    many: str


Bool = Annotated[bool, Strict(), _Says("a boolean", "booleans")]
Int = Annotated[int, Strict(), _Says("an integer", "integers")]
PosInt = Annotated[int, Strict(), Gt(0), _Says("a positive integer", "positive integers")]
Float = Annotated[float, Strict(), _Says("a finite number", "finite numbers")]
PosFloat = Annotated[float, Strict(), Gt(0), _Says("a positive number", "positive numbers")]
NonNegFloat = Annotated[float, Strict(), Ge(0), _Says("a number >= 0", "numbers >= 0")]
Str = Annotated[str, Strict(), _Says("a string", "strings")]
Name = Annotated[str, Strict(), Field(min_length=1), _Says("a non-empty string", "non-empty strings")]
Vector = Annotated[tuple[Float, ...], Field(min_length=1), _Says("a non-empty list of finite numbers", "lists of numbers")]
Matrix = Annotated[tuple[Vector, ...], Field(min_length=1), _Says("a matrix (a list of rows of numbers)", "matrices")]

#: Any value a TOML file can hold in a study table: a finite number, a string, a boolean, or a list of them.
TomlValue = TypeAliasType(
    "TomlValue",
    Annotated[Union[Bool, Int, Float, Str, tuple["TomlValue", ...]],  # noqa: UP007 - a recursive alias
              _Says("a finite number, a string, a boolean or a list of them", "TOML values")],
)


def _frozen_mapping(value: dict) -> Mapping:
    return types.MappingProxyType(value)


def _as_dict(value: Mapping, handler: Any) -> Any:
    return handler(dict(value))


#: A validated table kept read-only (a ``MappingProxyType``), serialised as the dict it wraps.
_Frozen = (AfterValidator(_frozen_mapping), WrapSerializer(_as_dict))


class _Table(BaseModel):
    """A table of a problem file: unknown keys refused, frozen, numbers finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, populate_by_name=False)


class ProblemMeta(_Table):
    """``[problem]``: the problem's name and where it comes from."""

    name: Name = Field(description="the problem's name (the report folder and the CLI's name for it)")
    title: Str = Field("", description="a one-line title")
    paper: Str = Field("", description="the paper (or 'none: ...')")
    report: Str | None = Field(None, description="the study (report) that covers this problem")
    extensions: tuple[Name, ...] = Field((), description="the study-specific tables this file adds")


class _StateSpaceForm(_Table):
    """The state-space fields of a plant or a controller table (``A, B, C[, D][, dt]``)."""

    A: Matrix
    B: Matrix
    C: Matrix
    D: Matrix | None = None
    dt: PosFloat | None = Field(None, description="s; continuous without it")

    def build(self, name: str = "") -> Plant:
        """The :class:`~workbench.plants.Plant`."""
        return Plant.from_ss(self.A, self.B, self.C, self.D, dt=self.dt, name=name)


class _TransferFunctionForm(_Table):
    """The transfer-function fields of a plant or a controller table (``num, den[, dt]``)."""

    num: Vector
    den: Vector
    dt: PosFloat | None = Field(None, description="s; continuous without it")

    def build(self, name: str = "") -> Plant:
        """The :class:`~workbench.plants.Plant`."""
        return Plant.from_tf(self.num, self.den, dt=self.dt, name=name)


class StateSpacePlant(_StateSpaceForm):
    r"""``[plant]`` in state space: :math:`\dot x = A x + B u`, :math:`y = C x + D u` (or the sampled
    :math:`x_{i+1} = A x_i + B u_i` when ``dt`` is given)."""


class TransferFunctionPlant(_TransferFunctionForm):
    r"""``[plant]`` as a transfer function :math:`\mathrm{num}(s)/\mathrm{den}(s)` (coefficients highest
    power first; ``num`` may be a list of numerators over ``den``, one per output)."""

    num: Vector | tuple[Vector, ...]


def _plant_form(v: Any) -> str | None:
    if isinstance(v, Mapping):
        return "state_space" if "A" in v else "transfer_function" if ("num" in v or "den" in v) else None
    return "state_space" if hasattr(v, "A") else "transfer_function" if hasattr(v, "num") else None


PlantSpec = Annotated[
    Annotated[StateSpacePlant, Tag("state_space")] | Annotated[TransferFunctionPlant, Tag("transfer_function")],
    Discriminator(_plant_form, custom_error_type="plant_form",
                  custom_error_message="needs A, B, C (state space) or num, den (transfer function)"),
]


class StateSpacePlantMember(StateSpacePlant):
    """A ``[[plant_set]]`` member in state space: its ``name`` and ``A, B, C[, D][, dt]``."""

    name: Name = Field(description="the member's name (in the check's rows)")


class TransferFunctionPlantMember(TransferFunctionPlant):
    """A ``[[plant_set]]`` member as a transfer function: its ``name`` and ``num, den[, dt]``."""

    name: Name = Field(description="the member's name (in the check's rows)")


PlantSetMember = Annotated[
    Annotated[StateSpacePlantMember, Tag("state_space")] | Annotated[TransferFunctionPlantMember, Tag("transfer_function")],
    Discriminator(_plant_form, custom_error_type="plant_form",
                  custom_error_message="needs A, B, C (state space) or num, den (transfer function)"),
]


class _ControllerTable(_Table):
    """What every ``[controller]`` form has: where learning acts and how a continuous controller is sampled."""

    learn_at: Literal["input", "reference"] = Field(
        "input", description="learning added to the control signal ('input') or as the loop's reference")
    method: Literal["zoh", "tustin"] = Field(
        "zoh", description="a continuous loop sampled as a whole with a zero-order hold, or the controller by Tustin")


class StateSpaceController(_StateSpaceForm, _ControllerTable):
    r"""``[controller]`` in state space, from the errors :math:`r - y` to the plant's inputs."""

    def build(self, name: str = "controller") -> Plant:
        """The controller :class:`~workbench.plants.Plant`."""
        return super().build(name)


class TransferFunctionController(_TransferFunctionForm, _ControllerTable):
    r"""``[controller]`` as a transfer function :math:`\mathrm{num}/\mathrm{den}` (highest power first)."""

    def build(self, name: str = "controller") -> Plant:
        """The controller :class:`~workbench.plants.Plant`."""
        return super().build(name)


class PIDController(_ControllerTable):
    r"""``[controller] kind = "PID"``: :math:`k_p + k_i / s + k_d s / (t_f s + 1)` (:func:`workbench.loops.PID`),
    Tustin-sampled at ``dt`` when given."""

    kind: Literal["PID"]
    kp: Float
    ki: Float = 0.0
    kd: Float = 0.0
    tf: PosFloat | None = Field(None, description="s: the derivative filter's time constant (needed when kd != 0)")
    dt: PosFloat | None = Field(None, description="s; continuous without it")

    def build(self, name: str = "PID") -> Plant:
        """The controller :class:`~workbench.plants.Plant` (:func:`workbench.loops.PID`)."""
        from .loops import PID

        return PID(self.kp, self.ki, self.kd, tf=self.tf, dt=self.dt, name=name)


def _controller_form(v: Any) -> str | None:
    if isinstance(v, Mapping):
        return "pid" if "kind" in v else _plant_form(v)
    return "pid" if hasattr(v, "kp") else _plant_form(v)


ControllerSpec = Annotated[
    Annotated[StateSpaceController, Tag("state_space")] | Annotated[TransferFunctionController, Tag("transfer_function")]
    | Annotated[PIDController, Tag("pid")],
    Discriminator(_controller_form, custom_error_type="controller_form",
                  custom_error_message='needs num, den or A, B, C (a linear controller), or kind = "PID" with kp'),
]


class Sampling(_Table):
    """``[sampling]``: the periods a continuous plant is sampled at (zero-order hold)."""

    T: PosFloat | Annotated[tuple[PosFloat, ...], Field(min_length=1)] | None = Field(
        None, description="s: one period or a list of periods")
    sweep: Annotated[tuple[PosFloat, PosFloat, PosInt], _Says("[start, stop, points]", "")] | None = Field(
        None, description="s, s, count: a log-spaced sweep of the period (studies)")

    @property
    def periods(self) -> tuple[float, ...]:
        """``T`` as a tuple (empty when not given)."""
        if self.T is None:
            return ()
        return tuple(float(t) for t in (self.T if isinstance(self.T, tuple) else (self.T,)))


class Trial(_Table):
    """``[trial]``: its length (``duration`` in s or ``N`` samples), the number of trials, a fine grid."""

    duration: PosFloat | None = Field(None, description="s")
    N: PosInt | None = Field(None, description="samples (instead of duration)")
    n_trials: PosInt | None = Field(None, description=f"trials to run (default {DEFAULT_N_TRIALS})")
    grid: PosFloat | None = Field(None, description="s: the grid of continuous-time laws")


class MeasuredData(_Table):
    r"""``[measured]``: the plant from data files, named relative to the problem file's folder and kept inside it
    (no absolute path, no ``..``, no symbolic link leading out; :func:`workbench.frf.load_frf`).

    ``frf`` is a measured frequency response (``.csv`` or ``.npz``, the formats of :mod:`workbench.frf`);
    ``trials`` an ``.npz`` of recorded trials (arrays ``u`` and ``y``, ``(N,)`` or ``(M, N)``, optional ``dt``)
    identified by least squares on ``structure`` (:func:`workbench.frf.identify_plant`: ``"fir"`` with ``n``
    taps, or ``"arx"`` with ``na``, ``nb``, ``delay``)."""

    frf: Name | None = Field(None, description="an FRF data file (.csv or .npz), relative to the problem file")
    trials: Name | None = Field(None, description="an .npz of recorded trials (u, y), relative to the problem file")
    dt: PosFloat | None = Field(None, description="s: the data's sampling period, if the files do not give it")
    structure: Literal["fir", "arx"] | None = Field(None, description="the identified model's structure (trials)")
    n: PosInt | None = Field(None, description="FIR taps")
    na: Annotated[int, Strict(), Ge(0), _Says("an integer >= 0", "integers >= 0")] | None = Field(
        None, description="ARX: the output lags")
    nb: PosInt | None = Field(None, description="ARX: the input taps")
    delay: Annotated[int, Strict(), Ge(0), _Says("an integer >= 0", "integers >= 0")] = Field(
        1, description="ARX: the input delay (samples)")


class PolynomialReference(_Table):
    r"""``[reference] kind = "polynomial"``: :math:`y_d(t) = \sum_j c_j t^{n-j}` (highest power first)."""

    kind: Literal["polynomial"]
    coefficients: Vector


class SinusoidReference(_Table):
    r"""``[reference] kind = "sinusoid"``: :math:`y_d(t) = a \sin(2 \pi f t + \varphi)`."""

    kind: Literal["sinusoid"]
    amplitude: Float = 1.0
    frequency: PosFloat = Field(description="Hz")
    phase: Float = Field(0.0, description="rad")


class StepReference(_Table):
    r"""``[reference] kind = "step"``: :math:`y_d(t) = v`."""

    kind: Literal["step"]
    value: Float = 1.0


ReferenceSpec = Annotated[PolynomialReference | SinusoidReference | StepReference, Field(discriminator="kind")]


class ExpectedSpec(_Table):
    """One ``[expected]`` entry: a value the check must find, within ``tol``, and its source."""

    value: Float
    tol: NonNegFloat = 0.0
    source: Name


class DesignSpec(_Table):
    """One ``[[design]]`` entry: its ``name``, its ``kind`` and the kind's parameters.

    Each registered kind has its own subclass (:func:`design_model`) whose further fields are the
    constructor parameters of the law (under the file's key, :data:`PARAMETER_ALIASES`).
    """

    name: Name = Field(description="the design's name (unique in the file)")
    kind: str

    #: The constructor parameter -> the file key, for this kind's fields.
    file_keys: ClassVar[Mapping[str, str]] = {}

    @property
    def params(self) -> dict[str, Any]:
        """The constructor arguments the file gives (by constructor name; the law's defaults fill the rest)."""
        return {k: getattr(self, k) for k in type(self).model_fields
                if k not in ("name", "kind") and k in self.model_fields_set}


#: A declared study table: its keys and TOML values (read-only).
ExtensionTable = Annotated[dict[str, TomlValue], *_Frozen]


# ---------------------------------------------------------------------------- the registry's schema
_TOML_SCALARS: dict[Any, Any] = {bool: Bool, int: Int, float: Float, str: Str}
_SEQUENCES = (list, tuple, Sequence, MutableSequence)


def _toml_type(annotation: Any, module: str = "") -> Any:
    """The members of ``annotation`` a TOML file can hold, as a validating type; None when there are none.

    ``bool``, ``int``, ``float``, ``str``, ``Literal[...]`` and ``None`` are kept; ``Sequence[X]``,
    ``list[X]``, ``tuple[X, ...]`` become tuples of the kept ``X``; a union keeps its kept members;
    anything else (``np.ndarray``, ``Plant``, ``LearningFilter``, callables, ...) is dropped. A missing
    annotation (or ``Any``) accepts any TOML value, which the constructor then checks.
    """
    if annotation is inspect.Parameter.empty or annotation is Any:
        return TomlValue
    if isinstance(annotation, str):  # not resolvable with the whole signature: try it alone
        try:
            import sys

            annotation = eval(annotation, vars(sys.modules[module]) if module in sys.modules else {})  # noqa: S307
        except Exception:  # noqa: BLE001 - an unresolvable hint accepts any TOML value
            return TomlValue
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is Annotated:
        return _toml_type(args[0], module)
    if typing_extensions.is_typeddict(annotation):
        return _toml_typeddict(annotation, module)
    if origin in (Union, types.UnionType):
        kept = [t for t in (_toml_type(a, module) for a in args) if t is not None]
        if not kept:
            return None
        return kept[0] if len(kept) == 1 else Union[tuple(kept)]  # noqa: UP007 - built at run time
    if annotation is type(None) or annotation is None:
        return type(None)
    if annotation in _TOML_SCALARS:
        return _TOML_SCALARS[annotation]
    if origin is Literal:
        return annotation if all(isinstance(v, (bool, int, float, str)) for v in args) else None
    if annotation in _SEQUENCES:
        return tuple[TomlValue, ...]
    if origin in _SEQUENCES:
        if origin is tuple and args and not (len(args) == 2 and args[1] is Ellipsis):
            items = [_toml_type(a, module) for a in args]
            return None if any(t is None for t in items) else tuple[tuple(items)]
        item = _toml_type(args[0], module) if args else TomlValue
        return None if item is None else tuple[item, ...]
    return None


def _toml_typeddict(td: Any, module: str) -> Any:
    """A ``TypedDict`` whose every value a TOML file can hold, as an inline table (unknown keys refused,
    optional keys kept optional); None when a value is code-only. The law gets the plain dict."""
    key = ("typeddict", td)
    if key in _CACHE:
        return _CACHE[key]
    # with postponed annotations, Python 3.11's __required_keys__ misses NotRequired: read the hints' wrappers
    hints = typing.get_type_hints(td, include_extras=True)
    fields: dict[str, Any] = {}
    optional: set[str] = set()
    for name, hint in hints.items():
        if typing.get_origin(hint) in (typing.NotRequired, typing_extensions.NotRequired):
            optional.add(name)
            hint = typing.get_args(hint)[0]
        elif typing.get_origin(hint) in (typing.Required, typing_extensions.Required):
            hint = typing.get_args(hint)[0]
        elif name not in td.__required_keys__:
            optional.add(name)
        tp = _toml_type(hint, getattr(td, "__module__", module))
        if tp is None or tp is type(None):
            return None
        fields[name] = typing_extensions.NotRequired[tp] if name in optional else tp
    table = typing_extensions.TypedDict(f"{td.__name__}Table", fields)  # type: ignore[operator] - functional form
    table.__pydantic_config__ = ConfigDict(extra="forbid", allow_inf_nan=False)  # type: ignore[attr-defined]
    keys = [f"{n} (optional)" if n in optional else n for n in hints]
    out = Annotated[table, _Says(f"an inline table {{{', '.join(keys)}}}", "inline tables")]
    _CACHE[key] = out
    return out


def _param_docs(cls: type) -> dict[str, str]:
    """``name -> first line of its description`` from the numpydoc Parameters section of the class or
    its constructor (cheap: a regex, empty when the docstrings have none)."""
    out: dict[str, str] = {}
    for doc in (inspect.getdoc(cls.__init__) or "", inspect.getdoc(cls) or ""):
        m = re.search(r"^Parameters\n-+\n(.*?)(?:^\S[^\n]*\n-+\n|\Z)", doc, re.S | re.M)
        if not m:
            continue
        for pm in re.finditer(r"^(\w+(?:, *\w+)*)\s*:[^\n]*\n((?: {2,}[^\n]*\n?)*)", m.group(1), re.M):
            text = " ".join(pm.group(2).split())
            for name in pm.group(1).split(","):
                out.setdefault(name.strip(), re.split(r"(?<=[a-z0-9)`])\. (?=[A-Z(])", text)[0].rstrip("."))
    return out


def _summary(cls: type) -> str:
    doc = inspect.getdoc(cls) or ""
    return " ".join(doc.split("\n\n")[0].split())


def _toml_default(value: Any) -> bool:
    if value is None or isinstance(value, (bool, str)):
        return True
    if isinstance(value, (int, float)):
        return math.isfinite(value)
    if isinstance(value, (list, tuple)):
        return all(_toml_default(v) for v in value)
    return False


@dataclass(frozen=True)
class _KindSchema:
    kind: str
    model: type[DesignSpec] | None  # None: a required parameter is code-only (the law needs code)
    code_only: tuple[str, ...]
    rows: tuple[tuple[str, str, str, str, str], ...]  # (file key, type, default, required, description)
    summary: str


def _kind_schema(kind: str, cls: type) -> _KindSchema:
    from .operators import registry

    aliases = PARAMETER_ALIASES.get(kind, {})
    docs = _param_docs(cls)
    fields: dict[str, Any] = {}
    rows, code_only, blocked = [], [], False
    for p in registry.parameters(cls):
        if p.name in _CONTEXT_PARAMETERS or p.name == "kind":
            continue
        tp = _toml_type(p.annotation, cls.__module__)
        if tp is None or tp is type(None):  # nothing a file can write but "leave it out"
            code_only.append(p.name)
            blocked = blocked or p.required
            continue
        key = aliases.get(p.name, p.name)
        desc = docs.get(p.name, "")
        if p.required:
            default: Any = ...
        elif _toml_default(p.default):
            default = tuple(p.default) if isinstance(p.default, list) else p.default
        else:  # a default a file cannot write (an object): the constructor's default applies when omitted
            default = None
            tp = Union[tp, None]  # noqa: UP007 - built at run time
        fields[p.name] = (tp, Field(default, alias=key, description=desc or None))
        rows.append((key, _describe(tp), "-" if p.required else repr(p.default), "yes" if p.required else "no",
                     desc + (f" (the constructor's `{p.name}`)" if key != p.name else "")))
    model = None
    if not blocked:
        model = create_model(f"{kind}Design", __base__=DesignSpec, __doc__=_summary(cls) or None,
                             kind=(Literal[kind], Field(description=_summary(cls) or None)), **fields)
        model.file_keys = types.MappingProxyType({k: aliases.get(k, k) for k in fields})
    return _KindSchema(kind, model, tuple(code_only), tuple(rows), _summary(cls))


_CACHE: dict[tuple, Any] = {}


def _kind_schemas() -> dict[str, _KindSchema]:
    """Every registered kind's schema, rebuilt when the registry changes."""
    from .operators import registry

    ops = registry.all_operators()
    key = ("kinds", tuple((k, id(c)) for k, c in ops))
    if key not in _CACHE:
        _CACHE.clear()
        _CACHE[key] = {k: _kind_schema(k, c) for k, c in ops}
    return _CACHE[key]


def design_kinds() -> list[str]:
    """The kinds a ``[[design]]`` entry can name: the registered laws that a file can configure."""
    return [k for k, s in _kind_schemas().items() if s.model is not None]


def design_model(kind: str) -> type[DesignSpec]:
    """The pydantic model of a ``[[design]]`` entry of ``kind`` (built from the registry).

    Raises
    ------
    UnknownKindError
        ``kind`` is not registered (the message lists the kinds).
    ProblemError
        The law has a required parameter a file cannot hold (it is built in code).
    """
    from .operators import registry

    registry.operator_class(kind)  # UnknownKindError lists the kinds
    ks = _kind_schemas()[kind]
    if ks.model is None:
        raise ProblemError(f"the learning law {kind!r} needs code-only parameters ({', '.join(ks.code_only)}):"
                           f" it cannot be declared in a problem file")
    return ks.model


def _spec_model() -> type[ProblemSpec]:
    """:class:`ProblemSpec` with ``design`` typed as the discriminated union of the registered kinds."""
    kinds = design_kinds()
    key = ("spec", tuple((k, id(design_model(k))) for k in kinds))
    if key not in _CACHE:
        if kinds:
            branches = tuple(Annotated[design_model(k), Tag(k)] for k in kinds)
            if len(branches) > 1:
                union: Any = Annotated[Union[branches], Field(discriminator="kind")]  # noqa: UP007 - built at run time
            else:
                union = design_model(kinds[0])
        else:
            union = DesignSpec
        _CACHE[key] = create_model("ProblemFile", __base__=ProblemSpec,
                                   design=(tuple[union, ...], Field((), description="the learning designs")))
    return _CACHE[key]


class ProblemSpec(BaseModel):
    """A problem file, typed and frozen (``problem.spec``).

    Attributes
    ----------
    problem : ProblemMeta
    plant : StateSpacePlant or TransferFunctionPlant or None
        The model.
    true_plant : StateSpacePlant or TransferFunctionPlant or None
        The plant the design is verified on.
    plant_set : tuple of StateSpacePlantMember or TransferFunctionPlantMember
        Further plants to verify on (the worst case over them is reported).
    controller : StateSpaceController or TransferFunctionController or PIDController or None
        Closed around the model and every true plant (``learn_at``, ``method``).
    sampling : Sampling
    trial : Trial
    reference : PolynomialReference or SinusoidReference or StepReference or None
    design : tuple of DesignSpec
        One subclass per kind (:func:`design_model`); ``designs`` is the same tuple.
    expected : mapping of str to ExpectedSpec
    sources : mapping of str to str
    extensions : mapping of str to mapping
        The declared study tables (``[problem] extensions``), as read.
    """

    model_config = ConfigDict(extra="allow", frozen=True, allow_inf_nan=False)
    __pydantic_extra__: dict[str, ExtensionTable] = Field(init=False)

    problem: ProblemMeta
    plant: PlantSpec | None = None
    true_plant: PlantSpec | None = Field(None, description="the plant the design is verified on (the form of [plant])")
    plant_set: tuple[PlantSetMember, ...] = Field((), description="plants the design is verified on, each with a name")
    controller: ControllerSpec | None = Field(None, description="a feedback controller closed around every plant")
    sampling: Sampling = Sampling()
    trial: Trial = Trial()
    measured: MeasuredData | None = Field(None, description="the plant from data files beside the problem file")
    reference: ReferenceSpec | None = None
    design: tuple[DesignSpec, ...] = ()
    expected: Annotated[dict[str, ExpectedSpec], *_Frozen] = Field(
        default_factory=dict, description='"<design>.<column>" = {value, tol, source}')
    sources: Annotated[dict[str, Name], *_Frozen] = Field(
        description='"table.key" = "where it comes from", for every number')

    @property
    def designs(self) -> tuple[DesignSpec, ...]:
        """The ``[[design]]`` entries, in file order."""
        return self.design

    @property
    def extensions(self) -> Mapping[str, Mapping[str, Any]]:
        """The declared study tables."""
        return types.MappingProxyType(dict(self.__pydantic_extra__ or {}))

    def as_data(self) -> dict[str, Any]:
        """The file's content again as plain TOML data (lists, file keys, only what the file set)."""
        return _plain(self.model_dump(mode="python", by_alias=True, exclude_unset=True))


def _plain(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (tuple, list)):
        return [_plain(v) for v in x]
    return x


def json_schema() -> dict[str, Any]:
    """The JSON Schema of problem files (``workbench schema``; shipped as ``problems/schema.json``).

    ``[[design]]`` entries are a discriminated union on ``kind``, one branch per registered law; study
    tables are ``additionalProperties`` (declare them in ``[problem] extensions``).
    """
    schema = _spec_model().model_json_schema(by_alias=True)
    schema["additionalProperties"]["description"] = "a study-specific table (declare it in [problem] extensions)"
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": "https://github.com/ilc-workbench/problems/schema.json",
            "title": "ILC workbench problem file",
            "description": "A problem file of the ILC workbench (TOML). Generated by `workbench schema` from the"
                           " operator registry: do not edit.", **{k: v for k, v in schema.items() if k != "title"}}


def json_schema_text() -> str:
    """:func:`json_schema` as the text of ``problems/schema.json`` (sorted keys, two-space indent)."""
    return json.dumps(json_schema(), indent=2, sort_keys=True) + "\n"


def design_kinds_markdown() -> str:
    """The table of design kinds and their parameters (``workbench schema --markdown``; in
    ``problems/README.md``)."""
    out = ["| kind | parameter | type | default | required | meaning |", "|---|---|---|---|---|---|"]
    for kind, ks in _kind_schemas().items():
        if ks.model is None:
            out.append(f"| `{kind}` | - | - | - | - | {_md(ks.summary)} (code only: needs {', '.join(ks.code_only)}) |")
            continue
        out.append(f"| `{kind}` | | | | | {_md(ks.summary)} |")
        for key, tp, default, req, desc in ks.rows:
            out.append(f"| | `{key}` | {_md(tp)} | {_md(default)} | {req} | {_md(desc)} |")
    return "\n".join(out) + "\n"


_KINDS_BLOCK = re.compile(r"(<!-- design-kinds: generated .*? -->\n)(.*?)(<!-- design-kinds: end -->)", re.S)


def write_schema_files(folder: str | Path | None = None) -> list[Path]:
    """Regenerate ``schema.json`` and the design-kinds table of ``README.md`` in ``folder`` (default: the
    problems folder) from the operator registry, each written atomically; returns the files written.

    What a new law needs after its ``@register`` (``workbench schema --write``, ``make schema``): the tests
    compare both files with the registry and fail while they are stale.
    """
    import os
    import tempfile

    if folder is None:
        from ._resources import _clone_problems

        clone = _clone_problems()
        if clone is None:
            raise ProblemError("write_schema_files: not running from the clone (the problem files are the installed"
                               " wheel's copy, which is not the source); give the folder to write")
        folder = clone
    folder = Path(folder)
    readme = folder / "README.md"
    text = readme.read_text()
    if not _KINDS_BLOCK.search(text):
        raise ProblemError(f"{readme}: lost its <!-- design-kinds: generated ... --> ... <!-- design-kinds: end --> block")
    contents = {folder / "schema.json": json_schema_text(),
                readme: _KINDS_BLOCK.sub(lambda m: m.group(1) + design_kinds_markdown() + m.group(3), text, count=1)}
    for path, body in contents.items():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(body)
        os.replace(tmp, path)
    return list(contents)


def _md(text: str) -> str:
    return " ".join(str(text).replace("|", "\\|").split())


# ---------------------------------------------------------------------------- messages
def _says(tp: Any, many: bool = False) -> str:
    """What a type expects, in words."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if isinstance(tp, TypeAliasType):
        return _says(tp.__value__, many)
    if origin is Annotated:
        for m in args[1:]:
            if isinstance(m, _Says) and (m.many or not many):
                return m.many if many else m.one
        return _says(args[0], many)
    if origin in (Union, types.UnionType):
        parts = [_says(a, many) for a in args if a is not type(None)]
        return " or ".join(dict.fromkeys(parts)) or "nothing"
    if origin is Literal:
        return ("one of " if len(args) > 1 else "") + ", ".join(repr(a) for a in args)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return ("lists" if many else "a list") + f" of {_says(args[0], True)}"
        return f"a list [{', '.join(_says(a) for a in args)}]"
    if tp is type(None):
        return "nothing"
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return "a table"
    return getattr(tp, "__name__", str(tp))


def _describe(tp: Any) -> str:
    return _says(tp)


def _found(x: Any) -> str:
    return f"{x!r} ({type(x).__name__})"


def _field_type(model: type[BaseModel], name: str) -> Any:
    f = model.model_fields[name]
    return Annotated[(f.annotation, *f.metadata)] if f.metadata else f.annotation


def _walk(data: Any, loc: Sequence[Any]) -> Any:
    node = data
    for part in loc:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def _messages(path: Path, data: Mapping[str, Any], errors: list[Any]) -> list[str]:
    """One line per faulty field: the file, the table, the field, what was expected, what was found.

    ``errors`` are pydantic's (``ValidationError.errors()``); the errors of one field (a union's
    members, a list's items) make one line, which states the field's whole type and its value.
    """
    lines: dict[tuple, str] = {}
    designs = data.get("design") if isinstance(data.get("design"), list) else []
    refs = {"polynomial": PolynomialReference, "sinusoid": SinusoidReference, "step": StepReference}
    plants = {"state_space": StateSpacePlant, "transfer_function": TransferFunctionPlant}
    members_models = {"state_space": StateSpacePlantMember, "transfer_function": TransferFunctionPlantMember}
    controllers = {"state_space": StateSpaceController, "transfer_function": TransferFunctionController,
                   "pid": PIDController}
    for err in errors:
        loc, typ = tuple(err["loc"]), err["type"]
        if not loc:
            continue
        table, rest = loc[0], loc[1:]
        model: type[BaseModel] | None = None
        if table in ("problem", "sampling", "trial"):
            model, where, raw = {"problem": ProblemMeta, "sampling": Sampling, "trial": Trial}[table], f"[{table}]", (table,)
        elif table in ("plant", "true_plant"):
            if typ == "plant_form":
                body = _walk(data, loc)
                lines[loc] = (f"{path}: [{table}] needs A, B, C (state space) or num, den (transfer function); found"
                              f" {sorted(body) if isinstance(body, Mapping) else _found(body)}")
                continue
            model, where, raw, rest = plants.get(rest[0]) if rest else None, f"[{table}]", (table,), rest[1:]
        elif table == "controller":
            if typ == "controller_form":
                body = _walk(data, loc)
                lines[loc] = (f'{path}: [controller] needs num, den or A, B, C (a linear controller), or kind = "PID"'
                              f" with kp; found {sorted(body) if isinstance(body, Mapping) else _found(body)}")
                continue
            if rest and rest[0] == "pid" and rest[1:] == ("kind",):
                lines[loc[:1]] = (f"{path}: [controller] kind: expected 'PID' (or no kind: num, den or A, B, C); found"
                                  f" {_found(_walk(data, ('controller', 'kind')))}")
                continue
            model = controllers.get(rest[0]) if rest else None
            where, raw, rest = "[controller]", ("controller",), rest[1:]
        elif table == "plant_set":
            members = data.get("plant_set") if isinstance(data.get("plant_set"), list) else []
            if len(loc) == 1:
                lines[loc] = f"{path}: plant_set: expected an array of tables ([[plant_set]]); found {_found(_walk(data, loc))}"
                continue
            i = loc[1]
            m = members[i] if isinstance(i, int) and i < len(members) and isinstance(members[i], Mapping) else None
            if m is None:
                lines[loc[:2]] = f"{path}: [[plant_set]] #{i + 1}: expected a table; found {_found(_walk(data, loc[:2]))}"
                continue
            where = f"[[plant_set]] '{m['name']}'" if isinstance(m.get("name"), str) else f"[[plant_set]] #{i + 1}"
            if typ == "plant_form":
                lines[loc[:2]] = (f"{path}: {where} needs a name and A, B, C (state space) or num, den (transfer"
                                  f" function); found {sorted(m)}")
                continue
            model, raw, rest = members_models.get(rest[1]) if len(rest) > 1 else None, ("plant_set", i), rest[2:]
        elif table == "reference":
            if typ in ("union_tag_invalid", "union_tag_not_found"):
                kind = _walk(data, (*loc, "kind"))
                lines[loc] = (f"{path}: [reference] kind: expected one of 'polynomial', 'sinusoid', 'step'; found "
                              + ("nothing" if kind is None else _found(kind)))
                continue
            model, where, raw, rest = refs.get(rest[0]) if rest else None, "[reference]", ("reference",), rest[1:]
        elif table == "design":
            if len(loc) == 1:
                lines[loc] = f"{path}: design: expected an array of tables ([[design]]); found {_found(_walk(data, loc))}"
                continue
            i = loc[1]
            d = designs[i] if isinstance(i, int) and i < len(designs) and isinstance(designs[i], Mapping) else None
            if d is None:
                lines[loc[:2]] = f"{path}: [[design]] #{i + 1}: expected a table; found {_found(_walk(data, loc[:2]))}"
                continue
            kind = d.get("kind")
            where = (f"[[design]] '{d['name']}'" if isinstance(d.get("name"), str) else f"[[design]] #{i + 1}") + (
                f" ({kind})" if isinstance(kind, str) else "")
            rest = rest[1:]
            if rest and rest[0] == kind:  # the union's tag
                rest = rest[1:]
            if typ in ("union_tag_invalid", "union_tag_not_found") or (typ == "literal_error" and rest == ("kind",)):
                lines[loc[:2]] = (f"{path}: {where} kind: " + ("missing" if kind is None else f"unknown kind {_found(kind)}")
                                  + f"; the registered kinds are {', '.join(design_kinds())}")
                continue
            if typ in ("model_type", "model_attributes_type", "dict_type") and not rest:
                lines[loc[:2]] = f"{path}: {where}: expected a table; found {_found(d)}"
                continue
            model = design_model(kind) if isinstance(kind, str) and kind in design_kinds() else None
            raw = ("design", i)
        elif table == "sources":
            if not rest:
                lines[loc] = f"{path}: [sources]: expected a table; found {_found(_walk(data, loc))}"
            else:
                lines[loc[:2]] = (f"{path}: [sources] {rest[0]!r}: expected a non-empty string (where the number comes"
                                  f" from); found {_found(_walk(data, loc[:2]))}")
            continue
        elif table == "expected":
            if len(rest) < 2:
                lines[loc[:2]] = (f"{path}: [expected]{f' {rest[0]!r}' if rest else ''}: expected a table {{value = ...,"
                                  f' tol = ..., source = "..."}}; found {_found(_walk(data, loc[:2]))}')
                continue
            model, where, raw, rest = ExpectedSpec, f"[expected] {rest[0]!r}", loc[:2], rest[1:]
        else:  # a declared study table
            if not rest:
                lines[loc] = f"{path}: [{table}]: expected a table; found {_found(_walk(data, loc))}"
            else:
                lines[loc[:2]] = f"{path}: [{table}] {rest[0]}: expected {_says(TomlValue)}; found {_found(_walk(data, loc[:2]))}"
            continue
        if not rest:
            lines[loc] = f"{path}: {where}: expected a table; found {_found(_walk(data, raw))}"
            continue
        key = rest[0]
        if model is None:
            lines[(*raw, key)] = f"{path}: {where} {key}: {err['msg']}"
            continue
        name = next((n for n, f in model.model_fields.items() if (f.alias or n) == key), None)
        if len(rest) > 1 and isinstance(_walk(data, (*raw, key)), Mapping):  # in an inline table (a q_filter): one line
            inner = rest[1]
            what = {"extra_forbidden": f"unknown key {inner!r}", "missing": f"{inner} missing"}.get(
                typ, f"{inner}: {err['msg'].lower()}; found {_found(_walk(data, (*raw, key, inner)))}")
            prefix = f"{path}: {where} {key}: "
            old = lines.get((*raw, key))
            body = (old.removeprefix(prefix).rsplit("; expected ", 1)[0] + ", " if old else "") + what
            lines[(*raw, key)] = f"{prefix}{body}; expected {_says(_field_type(model, name)) if name else err['msg']}"
            continue
        if typ == "extra_forbidden":
            allowed = sorted(f.alias or n for n, f in model.model_fields.items())
            what = f" for a {kind}" if table == "design" else ""
            lines[(*raw, key)] = f"{path}: {where}: unknown key {key!r}{what}; expected one of {allowed}"
            continue
        expected = _says(_field_type(model, name)) if name is not None else err["msg"]
        if typ == "missing":
            lines[(*raw, key)] = f"{path}: {where} {key}: missing; expected {expected}"
        else:
            lines[(*raw, key)] = f"{path}: {where} {key}: expected {expected}; found {_found(_walk(data, (*raw, key)))}"
    return list(lines.values())


# ---------------------------------------------------------------------------- the problem
@dataclass(frozen=True)
class Expected:
    """An expected value with its tolerance and its source."""

    value: float
    tol: float
    source: str

    def check(self, got: float) -> bool:
        """``|got - value| <= tol``."""
        return abs(got - self.value) <= self.tol


@dataclass(frozen=True, eq=False)
class VerificationPlant:
    """A plant a design is verified on (:meth:`Problem.verification_plants`).

    Attributes
    ----------
    role : {"true", "set"}
        The ``[true_plant]`` or a ``[[plant_set]]`` member.
    name : str
    plant : Plant
        Sampled (the :class:`workbench.ClosedLoop` when the problem has a ``[controller]``).
    """

    role: str
    name: str
    plant: Plant


@dataclass(frozen=True, eq=False)
class Problem:
    """A loaded and validated problem file.

    Attributes
    ----------
    name, path : str, Path
    data : mapping
        The file as read (TOML data); prefer the typed view :attr:`spec`.
    sources : mapping of str to str
    expected : mapping of str to Expected
    spec : ProblemSpec
        The typed, frozen view (parsed from ``data`` when not given).
    """

    name: str
    path: Path
    data: Mapping[str, Any]
    sources: Mapping[str, str]
    expected: Mapping[str, Expected]
    spec: ProblemSpec = field(default=None, repr=False)  # type: ignore[assignment] - set in __post_init__

    def __post_init__(self) -> None:
        if self.spec is None:
            object.__setattr__(self, "spec", _parse(Path(self.path), self.data))

    # ------------------------------------------------------------------ the raw view (kept)
    def get(self, dotted: str, default: Any = ...) -> Any:
        """The value at ``"table.key"`` (``default`` if given and missing, else ``ProblemError``)."""
        node: Any = self.data
        for part in dotted.split("."):
            if not isinstance(node, Mapping) or part not in node:
                if default is not ...:
                    return default
                raise ProblemError(f"{self.path}: missing field {dotted!r}")
            node = node[part]
        return node

    def source(self, dotted: str) -> str:
        """Where the value at ``dotted`` comes from (its own entry, else its table's)."""
        return self.sources.get(dotted, "") or _covering_source(self.sources, dotted)

    def plant(self, table: str = "plant", name: str | None = None) -> Plant:
        """The plant of table ``table``: ``A, B, C[, D]`` or ``num, den``, with optional ``dt`` (named ``name``,
        by default the problem's name)."""
        if table == "plant":
            spec = self.spec.plant
            if spec is None:
                raise ProblemError(f"{self.path}: no [plant] table")
        else:
            try:
                spec = TypeAdapter(PlantSpec).validate_python(self.get(table))
            except ValidationError as exc:
                raise ProblemError(f"{self.path}: [{table}] does not define a plant: "
                                   + "; ".join(e["msg"] for e in exc.errors(include_url=False))) from None
        try:
            return spec.build(name=self.name if name is None else name)
        except WorkbenchError as exc:
            raise ProblemError(f"{self.path}: [{table}] does not define a valid plant: {exc}") from exc

    def array(self, dotted: str) -> np.ndarray:
        """A numeric field as a float array."""
        return np.asarray(self.get(dotted), dtype=float)

    # ------------------------------------------------------------------ the derivations (the one place)
    @property
    def designs(self) -> tuple[DesignSpec, ...]:
        """The typed ``[[design]]`` entries."""
        return self.spec.design

    def design(self, name: str) -> DesignSpec:
        """The ``[[design]]`` entry called ``name`` (``ProblemError`` lists the names)."""
        for d in self.spec.design:
            if d.name == name:
                return d
        raise ProblemError(f"{self.path}: no design {name!r}; designs: {', '.join(d.name for d in self.spec.design)}")

    @property
    def periods(self) -> list[float]:
        """The sampling periods: ``[sampling] T`` (a number or a list), else the plant's ``dt``."""
        if self.spec.sampling.periods:
            return list(self.spec.sampling.periods)
        if self.spec.plant is not None and self.spec.plant.dt is not None:
            return [float(self.spec.plant.dt)]
        raise ProblemError(f"{self.path}: no sampling period: give [sampling] T or [plant] dt")

    def sampled_plant(self, T: float) -> Plant:
        """The model sampled at ``T`` with a zero-order hold, or as given when it is discrete with ``dt = T``;
        with a ``[controller]``, the sampled loop :class:`workbench.ClosedLoop` of the model and the controller."""
        return self._sampled("plant", self.plant(), T)

    def controller(self) -> Plant | None:
        """The ``[controller]`` as a controller :class:`~workbench.plants.Plant`, or None."""
        spec = self.spec.controller
        if spec is None:
            return None
        try:
            return spec.build()
        except WorkbenchError as exc:
            raise ProblemError(f"{self.path}: [controller] does not define a valid controller: {exc}") from exc

    def _sampled(self, table: str, p: Plant, T: float) -> Plant:
        K = self.controller()
        if K is None:
            if p.dt is None:
                return p.discretize(T)
            if abs(p.dt - T) > 1e-12 * T:
                raise ProblemError(f"{self.path}: [{table}] dt: the plant is sampled at {p.dt} s; [sampling] asks for {T} s")
            return p
        from .loops import ClosedLoop

        c = self.spec.controller
        try:
            return ClosedLoop(p, K, learn_at=c.learn_at, method=c.method, name=p.name, dt=T)
        except WorkbenchError as exc:
            raise ProblemError(f"{self.path}: [{table}] with [controller] at T = {T} s: {exc}") from exc

    def _measured(self) -> MeasuredData:
        if self.spec.measured is None:
            raise ProblemError(f"{self.path}: no [measured] table")
        return self.spec.measured

    def measured_frf(self):
        """The ``[measured] frf`` file as a :class:`~workbench.frf.MeasuredFRF` (its ``dt`` from the file or
        ``[measured] dt``), the path kept inside the problem file's folder."""
        from .frf import load_frf

        m = self._measured()
        if m.frf is None:
            raise ProblemError(f"{self.path}: [measured] frf: not given")
        try:
            return load_frf(m.frf, dt=m.dt, name=f"{self.name} (measured)", root=self.path.parent)
        except WorkbenchError as exc:
            raise ProblemError(f"{self.path}: [measured] frf: {exc}") from exc

    def measured_trials(self) -> tuple[np.ndarray, np.ndarray, float]:
        """``(u, y, dt)`` of the ``[measured] trials`` file (``.npz`` with ``u``, ``y`` and optionally ``dt``)."""
        m = self._measured()
        if m.trials is None:
            raise ProblemError(f"{self.path}: [measured] trials: not given")
        p = _data_path(self.path, "trials", m.trials)
        if p.suffix.lower() != ".npz" or not p.is_file():
            raise ProblemError(f"{self.path}: [measured] trials: {m.trials!r} must be an existing .npz file")
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: np.asarray(z[k]) for k in z.files}
        except (ValueError, OSError) as exc:
            raise ProblemError(f"{self.path}: [measured] trials: {m.trials!r} is not a readable NPZ ({exc})") from None
        unknown = set(arrays) - {"u", "y", "dt"}
        if unknown or not {"u", "y"} <= set(arrays):
            raise ProblemError(f"{self.path}: [measured] trials: {m.trials!r} must hold arrays u, y (and dt); found"
                               f" {sorted(arrays)}")
        dt = m.dt
        if "dt" in arrays:
            d = arrays["dt"]
            if d.shape != () or d.dtype.kind not in "iuf":
                raise ProblemError(f"{self.path}: [measured] trials: {m.trials!r}: dt must be a real scalar (seconds);"
                                   f" got an array of shape {d.shape} and dtype {d.dtype}")
            dt = float(d)
            if not np.isfinite(dt) or dt <= 0:
                raise ProblemError(f"{self.path}: [measured] trials: {m.trials!r}: dt must be a finite number > 0;"
                                   f" got {dt}")
        if dt is None:
            raise ProblemError(f"{self.path}: [measured] dt: the trials give no dt; set [measured] dt")
        if m.dt is not None and "dt" in arrays and not np.isclose(dt, m.dt, rtol=1e-12, atol=0.0):
            raise ProblemError(f"{self.path}: [measured] dt = {m.dt} conflicts with the trials' dt = {dt}")
        return arrays["u"], arrays["y"], dt

    def identified_plant(self) -> Plant:
        """The plant identified from ``[measured] trials`` on ``[measured] structure``
        (:func:`workbench.frf.identify_plant`)."""
        from .frf import identify_plant

        m = self._measured()
        u, y, dt = self.measured_trials()
        try:
            return identify_plant(u, y, dt, m.structure or "", n=m.n, na=m.na, nb=m.nb, delay=m.delay,
                                  name=f"{self.name} (identified)")
        except WorkbenchError as exc:
            raise ProblemError(f"{self.path}: [measured] trials: {exc}") from exc

    def true_plants(self, T: float) -> list[Plant]:
        """The sampled plants of :meth:`verification_plants` (named ``"true plant"`` and by the set's names)."""
        return [v.plant for v in self.verification_plants(T)]

    def verification_plants(self, T: float) -> list[VerificationPlant]:
        """The plants the design is verified on, sampled at ``T`` (each in the ``[controller]``'s loop): the
        ``[true_plant]`` (role ``"true"``, named ``"true plant"``), then every ``[[plant_set]]`` member (role
        ``"set"``, under its name). Empty when the file declares neither."""
        out = []
        if self.spec.true_plant is not None:
            true = self.plant("true_plant", "true plant")
            out.append(VerificationPlant("true", "true plant", self._sampled("true_plant", true, T)))
        for m in self.spec.plant_set:
            try:
                plant = m.build(name=m.name)
            except WorkbenchError as exc:
                raise ProblemError(f"{self.path}: [[plant_set]] '{m.name}' does not define a valid plant: {exc}") from exc
            out.append(VerificationPlant("set", m.name, self._sampled(f"[plant_set] '{m.name}'", plant, T)))
        return out

    def trial_length(self, T: float) -> int:
        r"""``N``: ``[trial] N``, or :math:`N = \mathrm{round}(\mathrm{duration} / T)`."""
        trial = self.spec.trial
        if trial.N is not None:
            return int(trial.N)
        if trial.duration is None:
            raise ProblemError(f"{self.path}: [trial]: needs duration (s) or N (samples)")
        N = int(round(trial.duration / T))
        if N < 1:
            raise ProblemError(f"{self.path}: [trial] duration: {trial.duration} s is shorter than the period {T} s")
        return N

    def reference_signal(self, t: Any, ny: int) -> np.ndarray:
        r"""The reference at the output times ``t`` as ``(N, ny)``, the same on every output:

        * polynomial: :math:`y_d(t) = \sum_{j=0}^{n} c_j t^{n-j}` (``coefficients``, highest power first);
        * sinusoid: :math:`y_d(t) = a \sin(2\pi f t + \varphi)`;
        * step: :math:`y_d(t) = v`.
        """
        ref = self.spec.reference
        if ref is None:
            raise ProblemError(f"{self.path}: no [reference] table")
        t = np.asarray(t, dtype=float)
        if isinstance(ref, PolynomialReference):
            y = np.polyval(np.asarray(ref.coefficients, dtype=float), t)
        elif isinstance(ref, SinusoidReference):
            y = ref.amplitude * np.sin(2 * np.pi * ref.frequency * t + ref.phase)
        else:
            y = np.full_like(t, float(ref.value))
        return np.repeat(y[:, None], int(ny), axis=1)

    @property
    def n_trials(self) -> int:
        """``[trial] n_trials`` (default :data:`DEFAULT_N_TRIALS`)."""
        n = self.spec.trial.n_trials
        return DEFAULT_N_TRIALS if n is None else int(n)

    def build_operator(self, design: DesignSpec | str, T: float) -> Any:
        """The learning law of one ``[[design]]`` entry (a :class:`DesignSpec` or its name) at period ``T``
        (:func:`build_design`)."""
        return build_design(self.design(design) if isinstance(design, str) else design, T, where=str(self.path))


def build_design(design: DesignSpec | Mapping[str, Any], T: float | None, where: str = "") -> Any:
    """A new learning law for one ``[[design]]`` entry: ``registry.create(kind, **params)``.

    The arguments are the parameters the entry gives (the law's defaults fill the rest); a constructor
    parameter ``name`` gets the design's name and ``dt`` the sampling period ``T`` (the other laws read
    the period from the lifted trial at design time). A raw mapping is validated first.

    Raises
    ------
    ProblemError
        The entry is malformed, or the law's constructor refuses a value (its message is kept).
    """
    from .operators import registry

    if not isinstance(design, DesignSpec):
        design = _validate_design(Path(where or "<design>"), design)
    kwargs = design.params
    accepted = {p.name for p in registry.parameters(design.kind)}
    for name, value in (("name", design.name), ("dt", None if T is None else float(T))):
        if name in accepted and name not in kwargs and value is not None:
            kwargs[name] = value
    try:
        return registry.create(design.kind, **kwargs)
    except (WorkbenchError, ValueError, TypeError) as exc:
        raise ProblemError(f"{where + ': ' if where else ''}[[design]] '{design.name}' ({design.kind}): {exc}") from exc


def _validate_design(path: Path, d: Mapping[str, Any]) -> DesignSpec:
    kind = d.get("kind") if isinstance(d, Mapping) else None
    if not isinstance(kind, str) or kind not in design_kinds():
        raise ProblemError(f"{path}: [[design]] '{d.get('name') if isinstance(d, Mapping) else d}' kind: unknown kind"
                           f" {kind!r}; the registered kinds are {', '.join(design_kinds())}")
    try:
        return design_model(kind).model_validate(dict(d))
    except ValidationError as exc:
        errors = [{**e, "loc": ("design", 0, *e["loc"])} for e in exc.errors(include_url=False)]
        raise ProblemError("\n".join(_messages(path, {"design": [dict(d)]}, errors))) from None


def _build_plant(path: Path, table: str, spec: Any, faults: list[str]) -> Plant | None:
    """The plant of a validated plant table, or None with the constructor's refusal added to ``faults``."""
    try:
        return spec.build()
    except WorkbenchError as exc:
        faults.append(f"{path}: {table} does not define a valid plant: {exc}")
        return None


def _covering_source(sources: Mapping[str, str], dotted: str) -> str:
    """The source of ``dotted`` or of its nearest enclosing name (``design.P.p`` -> ``design.P`` -> ``design``)."""
    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        s = sources.get(".".join(parts[:n]))
        if s:
            return s
    return ""


def _numbers(value: Any) -> Iterator[float]:
    if isinstance(value, (bool, str)):
        return
    if isinstance(value, (int, float)):
        yield float(value)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _numbers(v)
    elif isinstance(value, Mapping):  # an inline table (a design's q_filter)
        for v in value.values():
            yield from _numbers(v)


def _number_fields(data: Mapping[str, Any]) -> Iterator[str]:
    """The dotted name of every field that holds a number, outside ``[problem]``, ``[expected]`` and
    ``[sources]``; a design's fields are ``design.<NAME>.<key>``, a set member's ``plant_set.<NAME>.<key>``."""
    for table, body in data.items():
        if table in ("problem", "expected", "sources"):
            continue
        if table in ("design", "plant_set"):
            for d in body:
                for key, v in d.items():
                    if any(True for _ in _numbers(v)):
                        yield f"{table}.{d['name']}.{key}"
        elif isinstance(body, Mapping):
            for key, v in body.items():
                if any(True for _ in _numbers(v)):
                    yield f"{table}.{key}"


_STANDARD = ("problem", "plant", "true_plant", "plant_set", "controller", "sampling", "trial", "measured", "reference",
             "design", "expected", "sources")


def _parse(path: Path, data: Mapping[str, Any]) -> ProblemSpec:
    """Validate TOML data into a :class:`ProblemSpec`; ``ProblemError`` lists every fault, one a line."""
    for table in ("problem", "sources"):
        if not isinstance(data.get(table), Mapping):
            raise ProblemError(f"{path}: missing table [{table}]")
    ext = data["problem"].get("extensions", [])
    if not (isinstance(ext, list) and all(isinstance(e, str) for e in ext)):
        raise ProblemError(f"{path}: [problem] extensions: expected a list of table names; found {_found(ext)}")
    clash = sorted(set(ext) & set(_STANDARD))
    if clash:
        raise ProblemError(f"{path}: [problem] extensions: {clash} are standard tables, not study tables")
    unknown = [t for t in data if t not in _STANDARD and t not in ext]
    if unknown:
        raise ProblemError("\n".join(
            f"{path}: unknown table [{t}]; the standard tables are {list(_STANDARD)}; declare a study-specific"
            f" table in [problem] extensions (declared: {ext})" for t in unknown))
    designs = data.get("design", [])
    if isinstance(designs, list) and designs:  # a registered law that only code can build: say so, not 'unknown kind'
        from .operators import registry

        for d in designs:
            kind = d.get("kind") if isinstance(d, Mapping) else None
            if isinstance(kind, str) and kind in registry.OPERATORS and kind not in design_kinds():
                raise ProblemError(f"{path}: [[design]] '{d.get('name')}' kind: {_kind_schemas()[kind].code_only}"
                                   f" of {kind} are code-only: a {kind} cannot be declared in a problem file")
    # the registry (every law's module) is read only for a file with designs: a study file stays cheap
    model = _spec_model() if "design" in data else ProblemSpec
    try:
        spec = model.model_validate(dict(data))
    except ValidationError as exc:
        raise ProblemError("\n".join(_messages(path, data, exc.errors(include_url=False)))) from None
    # what one table cannot say alone
    faults: list[str] = []
    names = [d.name for d in spec.design]
    for n in dict.fromkeys(x for x in names if names.count(x) > 1):
        faults.append(f"{path}: [[design]] '{n}' name: used {names.count(n)} times; design names must be unique")
    if spec.design:
        for table in ("plant", "reference"):
            if getattr(spec, table) is None:
                faults.append(f"{path}: [{table}]: a problem with [[design]] entries needs a [{table}] table")
        if spec.trial.duration is None and spec.trial.N is None:
            faults.append(f"{path}: [trial]: a problem with [[design]] entries needs duration (s) or N (samples)")
        if spec.plant is not None and spec.plant.dt is None and spec.sampling.T is None:
            faults.append(f"{path}: [sampling] T: a continuous [plant] needs a sampling period (or give [plant] dt)")
    faults += _limit_faults(path, spec)
    faults += _measured_faults(path, spec)
    for table in ("true_plant", "plant_set", "controller"):
        if getattr(spec, table) and spec.plant is None:
            faults.append(f"{path}: [{table}]: needs the model, a [plant] table")
    members = [m.name for m in spec.plant_set]
    for n in dict.fromkeys(x for x in members if members.count(x) > 1):
        faults.append(f"{path}: [[plant_set]] '{n}' name: used {members.count(n)} times; member names must be unique")
    if spec.plant is not None:  # every plant of the file must have the model's inputs and outputs
        model = _build_plant(path, "[plant]", spec.plant, faults)
        for label, member in [("[true_plant]", spec.true_plant)] + [(f"[[plant_set]] '{m.name}'", m) for m in spec.plant_set]:
            if member is None or model is None:
                continue
            other = _build_plant(path, label, member, faults)
            if other is not None and (other.nu, other.ny) != (model.nu, model.ny):
                faults.append(f"{path}: {label}: has {other.nu} input(s) and {other.ny} output(s); the model [plant] has"
                              f" {model.nu} and {model.ny}")
    missing = list(dict.fromkeys(k for k in _number_fields(data) if not _covering_source(spec.sources, k)))
    if missing:
        faults.append(f"{path}: [sources]: every number needs its source (paper, table, figure or \"assumed: ...\");"
                      f" missing for: {', '.join(missing)}")
    if faults:
        raise ProblemError("\n".join(faults))
    T = spec.sampling.periods[0] if spec.sampling.periods else getattr(spec.plant, "dt", None)
    for d in spec.design:  # the laws' own checks of their values (NormOptimal(R=-1) ...), at load time
        build_design(d, T, where=str(path))
    return spec


def _data_path(path: Path, key: str, name: str) -> Path:
    """A ``[measured]`` file named relative to the problem file's folder, refused (``ProblemError``) if it leaves it."""
    from .frf import _inside

    try:
        return _inside(name, Path(path).parent, f"{path}: [measured] {key}")
    except WorkbenchError as exc:
        raise ProblemError(str(exc)) from None


def _measured_faults(path: Path, spec: ProblemSpec) -> list[str]:
    """``[measured]``: paths inside the problem's folder, and the structure's orders given with it."""
    m = spec.measured
    if m is None:
        return []
    faults = []
    for key in ("frf", "trials"):
        name = getattr(m, key)
        if name is not None:
            try:
                _data_path(path, key, name)
            except ProblemError as exc:
                faults.append(str(exc))
    if m.frf is None and m.trials is None:
        faults.append(f"{path}: [measured]: names no data file; give frf or trials")
    if m.trials is not None and m.structure is None:
        faults.append(f"{path}: [measured] structure: trials need a structure, 'fir' (with n) or 'arx' (na, nb, delay)")
    need = {"fir": ("n",), "arx": ("na", "nb")}.get(m.structure or "", ())
    for key in need:
        if getattr(m, key) is None:
            faults.append(f"{path}: [measured] {key}: missing; structure {m.structure!r} needs {', '.join(need)}")
    return faults


def _limit_faults(path: Path, spec: ProblemSpec) -> list[str]:
    """The trial count and every period's trial length against :mod:`workbench._limits` (the same limits as
    ``run_trials`` and ``lift``, ``WORKBENCH_LIMITS`` to raise them), at load time: an absurd file is refused
    before anything is built."""
    from ._limits import limit

    faults = []
    n_max, N_max = limit("n_trials"), limit("N")
    if spec.trial.n_trials is not None and spec.trial.n_trials > n_max:
        faults.append(f"{path}: [trial] n_trials: {spec.trial.n_trials} trials is above the limit {n_max}"
                      " (WORKBENCH_LIMITS=\"n_trials=...\" raises it)")
    periods = list(spec.sampling.periods) or ([spec.plant.dt] if spec.plant is not None and spec.plant.dt else [])
    if spec.trial.N is not None and spec.trial.N > N_max:
        faults.append(f"{path}: [trial] N: {spec.trial.N} samples is above the limit {N_max}"
                      " (WORKBENCH_LIMITS=\"N=...\" raises it)")
    elif spec.trial.N is None and spec.trial.duration is not None:
        for T in periods:
            if spec.trial.duration / T > N_max:
                faults.append(f"{path}: [trial] duration: {spec.trial.duration:g} s at T = {T:g} s is"
                              f" {spec.trial.duration / T:.3g} samples, above the limit {N_max}"
                              " (WORKBENCH_LIMITS=\"N=...\" raises it)")
                break
    return faults


def parse_problem(path: str | Path, data: Mapping[str, Any]) -> Problem:
    """A :class:`Problem` from TOML data already read (e.g. a modified copy of ``problem.data``)."""
    path = Path(path)
    spec = _parse(path, data)
    expected = {k: Expected(float(v.value), float(v.tol), v.source) for k, v in spec.expected.items()}
    return Problem(name=spec.problem.name, path=path, data=data, sources=dict(spec.sources), expected=expected,
                   spec=spec)


def validate_schema(path: Path, data: Mapping[str, Any]) -> None:
    """Validate TOML data as a problem file (every table, the designs, the sources).

    Raises ``ProblemError`` naming the file, the table and the field, what was expected and what was found.
    """
    _parse(Path(path), data)


def known_problems() -> list[str]:
    """Names of the problem files shipped in ``problems/``."""
    return sorted(p.stem for p in PROBLEMS_DIR.glob("*.toml"))


def as_problem(problem: Problem | str | Path | None, default: str | None = None, owner: str = "as_problem") -> Problem:
    """A loaded problem as it is, or loaded from a name in ``problems/`` or a path; ``None`` loads ``default``.

    Raises
    ------
    ArgumentTypeError
        Anything else (the message names ``owner``).
    """
    if problem is None and default is not None:
        problem = default
    if isinstance(problem, Problem):
        return problem
    if isinstance(problem, (str, Path)):
        return load_problem(problem)
    from .exceptions import ArgumentTypeError

    raise ArgumentTypeError(f"{owner}: problem must be a Problem, a name or a path; got {type(problem).__name__}")


def load_problem(name_or_path: str | Path) -> Problem:
    """Load and validate a problem: a name in ``problems/`` (``"kim_bien"``) or a path to a TOML file.

    Examples
    --------
    A problem shipped with the package, by name: its periods, trial length, designs and the source of a value:

    >>> from workbench.problems import load_problem
    >>> problem = load_problem("example_servo")
    >>> print(problem.name, problem.periods, problem.trial_length(0.01))
    example_servo [0.01, 0.002] 200
    >>> print([d.name for d in problem.designs])
    ['P-type', 'PD-type', 'NOILC', 'NOILC, bounded', 'SOCP filter']
    >>> print(problem.source("plant"))
    assumed: an example plant
    """
    p = Path(name_or_path)
    if p.suffix != ".toml":
        p = PROBLEMS_DIR / f"{name_or_path}.toml"
    if not p.is_file():
        raise ProblemError(f"no problem file {str(p)!r}; known problems: {', '.join(known_problems())}")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"{p}: not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:  # user input, not a bug: the file's bytes are not UTF-8 text
        raise ProblemError(f"{p}: not UTF-8 text (TOML files are UTF-8): {exc}") from exc
    except OSError as exc:  # unreadable: permissions, a vanished file, a device
        raise ProblemError(f"{p}: cannot be read ({type(exc).__name__}: {exc})") from exc
    except RecursionError as exc:  # arrays or inline tables nested beyond the parser's stack
        raise ProblemError(f"{p}: values nested too deeply to parse") from exc
    try:
        return parse_problem(p, data)
    except RecursionError as exc:  # a tree of tables nested beyond the validators' stack
        raise ProblemError(f"{p}: tables or arrays nested too deeply (a problem file is a few tables deep)") from exc


def __getattr__(name: str) -> Any:
    """``DESIGNS`` and ``TABLES`` (the hand-written schema's names, kept): derived from the typed schema."""
    if name == "DESIGNS":
        return {k: {key: (_checker(design_model(k), n), _says(_field_type(design_model(k), n)))
                    for n, key in design_model(k).file_keys.items()} for k in design_kinds()}
    if name == "TABLES":
        models = {"problem": ProblemMeta, "plant": None, "sampling": Sampling, "trial": Trial, "reference": None}
        out: dict[str, dict[str, tuple[Any, str]]] = {}
        for t, m in models.items():
            ms = {"plant": (StateSpacePlant, TransferFunctionPlant),
                  "reference": (PolynomialReference, SinusoidReference, StepReference)}.get(t, (m,))
            out[t] = {n: (_checker(mm, n), _says(_field_type(mm, n))) for mm in ms for n in mm.model_fields}
        return out
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _checker(model: type[BaseModel], name: str):
    adapter = TypeAdapter(_field_type(model, name), config=ConfigDict(allow_inf_nan=False))

    def check(x: Any) -> bool:
        try:
            adapter.validate_python(x)
            return True
        except ValidationError:
            return False

    return check
