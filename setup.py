"""Build hook: the wheel carries a copy of the problem files.

The metadata lives in ``pyproject.toml``; this file only extends ``build_py`` so that
``problems/*.toml`` and ``problems/README.md`` (the source, at the top of the repository) are copied
into ``workbench/_problems/`` of the build, and the data files the problems name (``problems/data/*.csv``,
``*.npz``, read through ``[measured]``) into ``workbench/_problems/data/``.
``workbench._resources.problems_dir`` reads that copy in an installed wheel and the source in the clone.
Editable installs copy nothing (they read the source).
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py as _build_py

_ROOT = Path(__file__).resolve().parent
_TARGET = Path("workbench") / "_problems"


def _problem_files() -> list[Path]:
    """The problem files to ship: ``problems/*.toml``, their documentation ``problems/README.md`` and the
    JSON Schema ``problems/schema.json`` that each file's ``#:schema ./schema.json`` line names."""
    src = _ROOT / "problems"
    files = sorted(src.glob("*.toml"))
    extra = [src / "README.md", src / "schema.json"]
    missing = [p.name for p in extra if not p.is_file()]
    if not files or missing:
        raise FileNotFoundError(f"setup.py: expected problems/*.toml, README.md and schema.json in {src}; "
                                f"found {[p.name for p in files]}, missing {missing}")
    return [*files, *extra]


def _data_files() -> list[Path]:
    """The measured data beside the problem files: ``problems/data/*.csv`` and ``*.npz`` (their generating script
    stays in the repository)."""
    src = _ROOT / "problems" / "data"
    return sorted([*src.glob("*.csv"), *src.glob("*.npz")])


class build_py(_build_py):
    """``build_py`` that also copies the problem files into ``workbench/_problems/``."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        target = Path(self.build_lib) / _TARGET
        self.mkpath(str(target))
        for src in _problem_files():
            self.copy_file(str(src), str(target / src.name))
        if _data_files():
            self.mkpath(str(target / "data"))
        for src in _data_files():
            self.copy_file(str(src), str(target / "data" / src.name))

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        outputs = super().get_outputs(include_bytecode)
        if getattr(self, "editable_mode", False):
            return outputs
        return [*outputs, *(str(Path(self.build_lib) / _TARGET / p.name) for p in _problem_files()),
                *(str(Path(self.build_lib) / _TARGET / "data" / p.name) for p in _data_files())]


setup(cmdclass={"build_py": build_py})
