"""Sphinx configuration of hyperbary's documentation.

Build: ``sphinx-build -W -b html docs docs/_build/html`` (the ``[docs]`` extra).
The API pages are generated from the packages' ``__all__`` (api/*.rst are
written here, at every build), so every public name is documented and a new
export cannot be forgotten.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))                       # _gallery_scraper
sys.path.insert(0, str(HERE.parent / "src"))        # the checkout's package, not an installed one
os.environ.setdefault("MPLBACKEND", "Agg")

import hyperbary  # noqa: E402

project = "hyperbary"
author = "hyperbary developers"
copyright = "2026, hyperbary developers"
release = version = hyperbary.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_click",
    "sphinx_gallery.gen_gallery",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "examples", "sg_execution_times.rst"]
default_role = "py:obj"
nitpicky = False

html_theme = "pydata_sphinx_theme"
html_title = "hyperbary"
# the single pages have no section navigation: no empty left sidebar
html_sidebars = {page: [] for page in ("getting_started", "conventions", "cli", "architecture")}
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 7,
    "secondary_sidebar_items": ["page-toc"],
}
html_static_path = []
html_show_sourcelink = False

autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": False}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

intersphinx_mapping = {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable/", None),
}
# the build must not need the network: intersphinx is only used when the
# inventories are cached locally (none by default)
intersphinx_mapping = {}
extensions.remove("sphinx.ext.intersphinx")

# --------------------------------------------------------------------------
# the API pages, from __all__

#: (page, title, module, intro); the names of ``hyperbary.__all__`` are grouped by the module
#: that defines them; the subpackages list their own ``__all__``.
API_PAGES = [
    ("hyperbary", "hyperbary (everything public)", "hyperbary",
     "Every name of ``hyperbary.__all__``, grouped by the module that defines it "
     "(``import hyperbary as hb``; ``hb.NAME``)."),
    ("plot", "hyperbary.plot", "hyperbary.plot", None),
    ("io", "hyperbary.io", "hyperbary.io", None),
    ("data", "hyperbary.data", "hyperbary.data", None),
    ("surface", "hyperbary.surface", "hyperbary.surface", None),
]

SECTION_TITLES = {
    "hyperbary._backends": "Backends (NumPy, numba, array API)",
    "hyperbary.models": "Models and conversions",
    "hyperbary.isometries": "Isometries",
    "hyperbary.geodesics": "Geodesics",
    "hyperbary.planar": "Planar polygons",
    "hyperbary.triangle": "Triangle coordinates (Section 4)",
    "hyperbary.coordinates": "Barycentric coordinates (Section 5)",
    "hyperbary.param": "Mesh parameterization (Section 7.1)",
    "hyperbary.mesh": "Meshes",
    "hyperbary.batch": "Batches of meshes (dask)",
    "hyperbary.deform": "Cage deformation (Section 7.2)",
    "hyperbary.morph": "Curve morphing (Section 7.3)",
    "hyperbary.tiling": "Tilings (Fig. 4)",
    "hyperbary.surface": "Surfaces of negative Euler characteristic (uniformization)",
    "hyperbary.data": "Built-in data",
    "hyperbary.io": "Files",
}


def _public(modname):
    return not any(part.startswith("_") for part in modname.split("."))


def _section_of(module_name, name, obj):
    """The section (a module path) where ``name`` of ``module_name.__all__`` is listed: the
    public module that defines it (for a constant, the one with its ``#:`` comment)."""
    mod = getattr(obj, "__module__", None) if (inspect.isclass(obj) or callable(obj)) else None
    if mod is None or not mod.startswith("hyperbary") or not _public(mod):
        from sphinx.pycode import ModuleAnalyzer

        holders = [m for m in _modules_holding(module_name, name, obj) if _public(m)]
        documented = [m for m in holders if ("", name) in ModuleAnalyzer.for_module(m).find_attr_docs()]
        mod = (documented or holders or [mod or module_name])[0]
    for key in sorted(SECTION_TITLES, key=len, reverse=True):
        if mod == key or mod.startswith(key + "."):
            return key
    return mod


def _modules_holding(package, name, obj):
    """The submodules of ``package`` that bind ``name`` to ``obj`` (where a ``#:`` comment may be)."""
    import pkgutil

    found = []
    for info in pkgutil.walk_packages(importlib.import_module(package).__path__, package + "."):
        if ".cli" in info.name:
            continue
        try:
            m = importlib.import_module(info.name)
        except Exception:  # pragma: no cover - an optional dependency missing
            continue
        if vars(m).get(name) is obj:
            found.append(info.name)
    return found


def _write_api_pages(app):
    out = HERE / "api"
    out.mkdir(exist_ok=True)
    for page, title, module_name, intro in API_PAGES:
        mod = importlib.import_module(module_name)
        lines = [title, "=" * len(title), "", f".. currentmodule:: {module_name}", ""]
        doc = inspect.getdoc(mod) or ""
        lines += [intro or doc.split("\n\n")[0].replace("\n", " "), ""]
        if module_name == "hyperbary":
            groups = {}
            for name in mod.__all__:
                groups.setdefault(_section_of(module_name, name, getattr(mod, name)), []).append(name)
            order = [k for k in SECTION_TITLES if k in groups] + sorted(set(groups) - set(SECTION_TITLES))
            for key in order:
                sec = SECTION_TITLES.get(key, key)
                lines += [sec, "-" * len(sec), "", ".. autosummary::", "   :toctree: generated", ""]
                lines += [f"   {name}" for name in groups[key]] + [""]
        else:
            import hyperbary

            # classes re-exported by hyperbary have their page there (a second one would
            # describe the same object twice); this page links to it
            top = [n for n in mod.__all__ if inspect.isclass(getattr(mod, n))
                   and getattr(hyperbary, n, None) is getattr(mod, n)]
            own = [n for n in mod.__all__ if n not in top]
            lines += ["Module documentation", "-" * 20, "", f".. automodule:: {module_name}",
                      "   :no-members:", "   :no-index:", "",
                      "Public names", "-" * 12, "", ".. autosummary::", "   :toctree: generated", ""]
            lines += [f"   {name}" for name in own] + [""]
            if top:
                lines += ["Also here, documented with ``hyperbary``: "
                          + ", ".join(f":class:`hyperbary.{n}`" for n in top) + ".", ""]
        text = "\n".join(lines)
        path = out / f"{page}.rst"
        if not path.exists() or path.read_text() != text:      # unchanged pages keep their mtime
            path.write_text(text)


# --------------------------------------------------------------------------
# the gallery

_have_torch = importlib.util.find_spec("torch") is not None
_have_dask = importlib.util.find_spec("dask") is not None
_skip = [name for name, ok in (("plot_torch_fit", _have_torch), ("plot_dask", _have_dask)) if not ok]

sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    # run every example but those whose optional dependency is missing (they are shown, not run)
    "filename_pattern": r"/plot_(?!{})".format("|".join(_skip)) if _skip else r"/plot_",
    "ignore_pattern": r"__init__\.py|_scraper\.py",
    "image_scrapers": ("_gallery_scraper.figure_scraper",),
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "plot_gallery": "True",
    "abort_on_example_error": True,
    "min_reported_time": 1,
    "write_computation_times": False,
}


def _constant_docstrings(app, what, name, obj, options, lines):
    """A re-exported constant shows its type's docstring (tuple, ndarray) unless its ``#:``
    comment is found: take the comment from the module that defines it, else show its value."""
    def words(text):
        return " ".join(text.split())

    own = words(type(obj).__doc__ or "")
    if what not in ("data", "attribute") or not own or own not in words("\n".join(lines)):
        return
    from sphinx.pycode import ModuleAnalyzer

    package, short = name.rsplit(".", 1)
    for modname in _modules_holding(package, short, obj) + [package]:
        try:
            doc = ModuleAnalyzer.for_module(modname).find_attr_docs().get(("", short))
        except Exception:  # pragma: no cover - no source
            doc = None
        if doc:
            lines[:] = [line for line in doc if line.strip()] + [""]
            return
    text = " ".join(repr(obj).split())
    lines[:] = [f"A constant: ``{text if len(text) < 300 else text[:300] + ' ...'}``."]


def setup(app):
    app.connect("autodoc-process-docstring", _constant_docstrings, priority=100)   # before numpydoc


# before autosummary reads them (it generates its stubs when the builder starts)
_write_api_pages(None)
