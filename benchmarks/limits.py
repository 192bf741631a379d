"""Issue 14's targets in one table: every benchmark's ratios against the yardsticks measured in the same run.

Run by hand: ``.venv/bin/python benchmarks/limits.py [--quick] [--only noilc,riccati,...] [--write]``.
Each benchmark module of this folder that has a ``ratios(quick)`` function contributes rows
``{"target", "measured", "limit", "unit", "detail"}``; a row is "met" when ``measured <= limit``.
``--write`` replaces the table between the markers of ``benchmarks/README.md`` (the latest table kept).
Ratios are CPU-bound timings on this machine (2 cores): run it on a quiet machine; a loaded one inflates
the absolute times, and the ratios less so (each yardstick runs in the same process, just before or after).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib.util
import os
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODULES = ("noilc", "riccati", "foundation", "criteria", "arm", "sweeps")
BEGIN, END = "<!-- limits table begin -->", "<!-- limits table end -->"


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"benchmarks_{name}", HERE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


def collect(names: list[str], quick: bool) -> list[dict]:
    rows: list[dict] = []
    for name in names:
        mod = load(name)
        if not hasattr(mod, "ratios"):
            continue
        t0 = time.perf_counter()
        try:
            got = mod.ratios(quick=quick)
        except Exception as exc:  # noqa: BLE001 - one broken benchmark must not hide the others' rows
            got = [{"target": f"{name}: failed", "measured": float("nan"), "limit": float("nan"), "unit": "",
                    "detail": f"{type(exc).__name__}: {exc}"}]
        for row in got:
            rows.append({"benchmark": name, **row})
        print(f"  {name}: {len(got)} rows in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return rows


def _fmt(v: float, unit: str) -> str:
    if v != v:  # NaN
        return "-"
    return f"{v:.3g} s" if unit == "s" else f"{v:.3g}x"


def table(rows: list[dict]) -> str:
    head = "| benchmark | target | measured | limit | met | detail |\n| --- | --- | --- | --- | --- | --- |"
    lines = [head]
    for r in rows:
        met = "-" if r["measured"] != r["measured"] or r["limit"] != r["limit"] else \
            ("yes" if r["measured"] <= r["limit"] else "no")
        detail = str(r.get("detail", "")).replace("|", "/")
        lines.append(f"| {r['benchmark']} | {r['target']} | {_fmt(r['measured'], r['unit'])} |"
                     f" {_fmt(r['limit'], r['unit'])} | {met} | {detail} |")
    return "\n".join(lines)


def write_readme(text: str, quick: bool) -> None:
    path = HERE / "README.md"
    stamp = (f"Measured {_dt.date.today().isoformat()} on {platform.machine()}, {os.cpu_count()} cores, Python"
             f" {platform.python_version()}{' (--quick)' if quick else ''}: `python benchmarks/limits.py --write`.")
    block = f"{BEGIN}\n{stamp}\n\n{text}\n{END}"
    old = path.read_text() if path.exists() else f"# Benchmarks\n\n{BEGIN}\n{END}\n"
    if BEGIN in old and END in old:
        new = old[: old.index(BEGIN)] + block + old[old.index(END) + len(END):]
    else:
        new = old.rstrip() + "\n\n" + block + "\n"
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(new)
    os.replace(tmp, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the small sizes of each benchmark")
    ap.add_argument("--only", default="", help="comma-separated benchmark names (default: all)")
    ap.add_argument("--write", action="store_true", help="keep the table in benchmarks/README.md")
    args = ap.parse_args()
    names = [n for n in (args.only.split(",") if args.only else MODULES) if n]
    unknown = sorted(set(names) - set(MODULES))
    if unknown:
        ap.error(f"unknown benchmark(s) {unknown}; have {list(MODULES)}")
    rows = collect(names, args.quick)
    text = table(rows)
    print(text)
    if args.write:
        write_readme(text, args.quick)


if __name__ == "__main__":
    main()
