"""A sphinx-gallery image scraper for the figures of :mod:`workbench.plots`.

``workbench.plots`` returns :class:`matplotlib.figure.Figure` objects that pyplot does not manage (no
global state), so sphinx-gallery's own ``"matplotlib"`` scraper (``plt.get_fignums()``) does not see
them. This scraper saves every such Figure that a code block leaves in the example's namespace (a
variable, or inside a list, tuple or dict), once, in the order they appear.
"""

from __future__ import annotations

from textwrap import indent
from typing import Any

__all__ = ["figure_scraper"]


def _figures(value: Any) -> list[Any]:
    from matplotlib.figure import Figure

    if isinstance(value, Figure):
        return [value]
    if isinstance(value, (list, tuple)):
        return [v for v in value if isinstance(v, Figure)]
    if isinstance(value, dict):
        return [v for v in value.values() if isinstance(v, Figure)]
    return []


def figure_scraper(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any], **kwargs: Any) -> str:
    """Save the unmanaged Figures new in this block; the reST that embeds them (sphinx-gallery's API)."""
    from sphinx_gallery.scrapers import HLIST_HEADER, HLIST_IMAGE_MATPLOTLIB, figure_rst

    seen = block_vars.setdefault("_workbench_figures_seen", [])   # the objects (ids can be reused)
    new = []
    for value in list(block_vars["example_globals"].values()):
        for fig in _figures(value):
            if fig.canvas.manager is None and not any(fig is s for s in seen) and not any(fig is n for n in new):
                new.append(fig)
    rsts = []
    for fig, path in zip(new, block_vars["image_path_iterator"], strict=False):
        fig.savefig(path, **kwargs)
        seen.append(fig)
        rsts.append(figure_rst([path], gallery_conf["src_dir"]))
    if len(rsts) == 1:
        return rsts[0]
    if not rsts:
        return ""
    rsts = [r.replace(":class: sphx-glr-single-img", ":class: sphx-glr-multi-img") for r in rsts]
    return HLIST_HEADER + "".join(HLIST_IMAGE_MATPLOTLIB + indent(r, " " * 6) for r in rsts)
