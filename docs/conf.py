"""Sphinx configuration of sfxeh's documentation (MyST Markdown, autodoc, sphinx-click).

Build it as CI does, warnings as errors:

    python -m sphinx -W --keep-going -b html docs docs/_build/html

with the ``[docs]`` extra installed (``pip install '.[docs]'``).
"""

from __future__ import annotations

import sfxeh

project = "sfxeh"
author = "sfxeh developers"
copyright = "sfxeh developers"  # noqa: A001 (Sphinx's name for it)
release = sfxeh.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx_click",
]

# Options and commands keep their two hyphens (--json), not an en dash.
smartquotes = False

source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "README.md"]

# MyST: `{role}` and ```{directive}``` blocks, ::: fences, heading anchors for links such as
# [expect:](scenario-files.md#what-expect-means).
myst_enable_extensions = ["colon_fence", "deflist", "fieldlist"]
myst_heading_anchors = 3

# autodoc: the public names of `sfxeh`, documented where `import sfxeh` finds them; the
# docstrings use Sphinx roles, so they are rendered as reStructuredText.
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False}

def _plain_help(app: object, ctx: object, lines: list[str]) -> None:
    """Click's help texts are plain text, not reStructuredText: escape the characters that
    would start markup in them (``*.yaml``, ```sfxeh run --learn```)."""
    for index, line in enumerate(lines):
        lines[index] = line.replace("\\", "\\\\").replace("*", "\\*").replace("`", "\\`")


def setup(app: object) -> None:
    for event in ("sphinx-click-process-description", "sphinx-click-process-epilog"):
        app.connect(event, _plain_help)  # type: ignore[attr-defined]


html_theme = "furo"
html_title = f"sfxeh {release}"
html_static_path: list[str] = []
