"""Sphinx configuration of swmr's API reference (autodoc + napoleon: the docstrings are Google style).

Build (warnings are errors, as ``.ci/run`` builds it)::

    pip install -e ".[docs]"
    sphinx-build -W --keep-going -b html docs/api build/docs

Each page of a module group holds the line ``.. swmr-modules::``; it is replaced, when the page is
read, by an ``automodule`` section for each module of swmr that ``GROUPS`` puts on that page
(``fnmatch`` patterns, in their order). A module that no group takes is a warning (so an error with
``-W``): a new module gets a page, or the build fails.
"""

import fnmatch
import pkgutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))  # this checkout's swmr, not an installed one

project = "swmr"
author = "the swmr authors"
copyright = "the swmr authors, BSD 3-Clause"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon"]
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # "Attributes:" as instance variables: no duplicate entries beside the dataclass fields
napoleon_custom_sections = [("Derived on construction", "params_style")]  # swmr.urdf_arm.ArmSpec's computed fields
# each object on the page of the module that defines it: a package's re-exports (its __all__) are not repeated
autodoc_default_options = {"members": True, "member-order": "bysource", "show-inheritance": True,
                           "ignore-module-all": True}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True  # defaults as written (PAPER, DEFAULT_MU), not their reprs
exclude_patterns = ["_build"]
html_theme = "alabaster"

GROUPS = {  # page -> the modules on it (fnmatch patterns)
    "package": ["swmr", "swmr.errors"],
    "scenarios": ["swmr.params", "swmr.params_io", "swmr.maneuver", "swmr.standard_maneuvers", "swmr.scenario_file",
                  "swmr.scenario_reference", "swmr.terrain", "swmr.iso8608", "swmr.limits", "swmr.validate"],
    "simulation": ["swmr.model", "swmr.simulate", "swmr.batch", "swmr.dynamics", "swmr.forces", "swmr.tire",
                   "swmr.traction", "swmr.driver", "swmr.equilibrium", "swmr.step_size", "swmr.frames", "swmr.lie",
                   "swmr.arm_geometry"],
    "compiled": ["swmr.compiled", "swmr.compiled.*"],
    "results": ["swmr.result", "swmr.channels", "swmr.result_files", "swmr.result_writer", "swmr.run_summary", "swmr.checks",
                "swmr.metrics", "swmr.iso2631", "swmr.plots", "swmr.stability", "swmr.stability.*", "swmr.sweep",
                "swmr.sweep_report"],
    "verification": ["swmr.closed_form", "swmr.analytical", "swmr.verify", "swmr.verify.*", "swmr.crosscheck",
                     "swmr.crosscheck.*"],
    "urdf": ["swmr.urdf_arm", "swmr.urdf_base"],
    "viewer": ["swmr.viz", "swmr.viz.*"],
    "cli": ["swmr.cli", "swmr.cli.*"],
}
SKIPPED = {"swmr.__main__"}  # ``python -m swmr``: runs the command line when imported


def swmr_modules() -> list[str]:
    """Every module of the package, found on disk (packages are imported to find their modules)."""
    import swmr

    names = ["swmr"] + [m.name for m in pkgutil.walk_packages(swmr.__path__, "swmr.")]
    return sorted(n for n in names if n not in SKIPPED)


def _page_modules(page: str, modules: list[str]) -> list[str]:
    out = []
    for pattern in GROUPS[page]:
        out += [m for m in modules if fnmatch.fnmatchcase(m, pattern) and m not in out]
    return out


def _expand(app, docname, source):
    if docname not in GROUPS:
        return
    sections = []
    for name in _page_modules(docname, app.config.swmr_module_list):
        sections.append(f"{name}\n{'-' * len(name)}\n\n.. automodule:: {name}\n")
    source[0] = source[0].replace(".. swmr-modules::\n", "\n".join(sections))


def _check_coverage(app, config):
    from sphinx.util import logging

    modules = swmr_modules()
    config.swmr_module_list = modules
    placed = {m for page in GROUPS for m in _page_modules(page, modules)}
    for name in modules:
        if name not in placed:
            logging.getLogger(__name__).warning(f"module {name} is on no page of the API reference: "
                                                "add it to GROUPS in docs/api/conf.py")


def setup(app):
    app.add_config_value("swmr_module_list", [], "env")
    app.connect("config-inited", _check_coverage)
    app.connect("source-read", _expand)
