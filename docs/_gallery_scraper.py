"""A sphinx-gallery image scraper for figures made without pyplot.

hyperbary.plot draws on :class:`matplotlib.figure.Figure` objects with their
own Agg canvas (never pyplot's global state), so sphinx-gallery's matplotlib
scraper does not see them.  This one saves every Figure that a code block left
in the example's namespace and that was not shown before (as a variable, or in
a list, tuple or dict of them).
"""

from __future__ import annotations

from matplotlib.figure import Figure
from sphinx_gallery.scrapers import figure_rst

_SEEN_KEY = "_hyperbary_figures_seen"


def _figures(value, depth=0):
    if isinstance(value, Figure):
        yield value
    elif depth < 2 and isinstance(value, (list, tuple)):
        for v in value:
            yield from _figures(v, depth + 1)
    elif depth < 2 and isinstance(value, dict):
        for v in value.values():
            yield from _figures(v, depth + 1)


def figure_scraper(block, block_vars, gallery_conf, **kwargs):
    """Save the new figures of the block; return their rST."""
    env = block_vars["example_globals"]
    seen = env.setdefault(_SEEN_KEY, [])          # the figures themselves: ids could be reused
    paths = []
    for fig in [f for name, v in list(env.items()) if not name.startswith("_") for f in _figures(v)]:
        if any(fig is s for s in seen):
            continue
        seen.append(fig)
        path = next(block_vars["image_path_iterator"])
        fig.savefig(path, dpi=100, bbox_inches="tight")
        paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])
