"""Design reports: ``report.md``, PNG figures and ``numbers.json`` under ``reports/out/<name>/``.

A report is a deterministic function of its problem file and the workbench version: no time
stamps, fixed seeds, and the versions of Python, the workbench and its numerical libraries
recorded beside the numbers.
"""

from __future__ import annotations

import json
import math
import platform
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

#: Where reports go unless told otherwise (the repository's ``reports/out``).
OUT_DIR = Path(__file__).resolve().parent.parent / "reports" / "out"

_PACKAGES = ("workbench", "numpy", "scipy", "control", "slycot", "cvxpy", "clarabel", "casadi", "matplotlib")


def versions() -> dict[str, str]:
    """Versions of Python and of the packages the numbers depend on."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else str(v)  # JSON has no inf/nan
    if isinstance(x, complex):
        return {"re": x.real, "im": x.imag}
    return x


def markdown_table(header: list[str], rows: list[list[Any]], fmt: str = ".4g") -> str:
    """A GitHub-flavoured markdown table; floats formatted with ``fmt``."""

    def cell(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return format(float(v), fmt)
        return str(v).replace("|", "\\|")

    lines = ["| " + " | ".join(h.replace("|", "\\|") for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


@dataclass
class Report:
    """Collects the sections, figures and numbers of one report, then writes them.

    Usage::

        rep = Report("kim_bien", title="...")
        rep.section("Plant", "text ...")
        rep.figure("outputs", fig, caption="...")
        rep.numbers["conditions"] = {...}
        rep.write()
    """

    name: str
    title: str
    out_root: Path = OUT_DIR
    numbers: dict[str, Any] = field(default_factory=dict)
    _parts: list[str] = field(default_factory=list)

    @property
    def directory(self) -> Path:
        """``out_root / name``."""
        return Path(self.out_root) / self.name

    def section(self, heading: str, body: str) -> None:
        """Append a ``##`` section."""
        self._parts.append(f"## {heading}\n\n{body.strip()}\n")

    def figure(self, stem: str, fig, caption: str) -> Path:
        """Save a matplotlib figure as ``<stem>.png`` and reference it in the report."""
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / f"{stem}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": None})
        import matplotlib.pyplot as plt

        plt.close(fig)
        self._parts.append(f"![{caption}]({path.name})\n\n*{caption}*\n")
        return path

    def write(self) -> Path:
        """Write ``report.md`` and ``numbers.json``; returns the report directory."""
        self.directory.mkdir(parents=True, exist_ok=True)
        v = versions()
        self.numbers["versions"] = v
        ver = ", ".join(f"{k} {val}" for k, val in v.items())
        text = f"# {self.title}\n\n" + "\n".join(self._parts) + f"\n---\nVersions: {ver}\n"
        (self.directory / "report.md").write_text(text)
        (self.directory / "numbers.json").write_text(
            json.dumps(_jsonable(self.numbers), indent=2, sort_keys=True) + "\n"
        )
        return self.directory
