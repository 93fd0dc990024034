"""Sphinx configuration of ``make docs``: the API reference from the numpydoc docstrings, the pages of docs/ in
MyST Markdown, and the tutorials of examples/ (docs/tutorials links there) executed in a kernel by myst-nb."""

from importlib.metadata import version as _version

project = "slosh"
author = "the slosh developers"
release = version = _version("slosh")

extensions = ["myst_nb", "sphinx.ext.autodoc", "numpydoc", "sphinx.ext.mathjax"]

# the tutorials are Jupytext percent scripts: plain-text diffs, runnable as scripts, run by the tests without a kernel
nb_custom_formats = {".py": ["jupytext.reads", {"fmt": "py:percent"}]}
nb_execution_mode = "force"  # every build runs them afresh: the outputs shown are the current code's
nb_execution_timeout = 600
nb_execution_raise_on_error = False  # reported as a warning with the failing cell and its traceback; -W fails the build
nb_execution_show_tb = True
nb_merge_streams = True

myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3

exclude_patterns = ["_build", "conf.py", "figures", "**/.ipynb_checkpoints", "**/__pycache__"]

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
numpydoc_show_class_members = False  # members are listed by autodoc, not as autosummary tables
numpydoc_xref_param_type = False

html_theme = "alabaster"
html_title = f"slosh {release}"
html_static_path = []
