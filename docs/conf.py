"""Sphinx configuration of the documentation site: ``python -m sphinx -W -n -b html docs site``.

Sphinx, not MkDocs: the docstrings are reStructuredText with Sphinx roles (``:class:``,
``:func:``, ``:data:``), which autodoc renders and resolves as they are; the pages are Markdown
(MyST). ``-n`` (nitpicky) makes every cross-reference that does not resolve a warning and ``-W``
a warning an error, so a broken reference fails the build (``tests/test_docs.py``). References
to other packages (numpy, Gymnasium, torch, the standard library) are not linked: the build runs
offline, without intersphinx inventories.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import redundant_env  # noqa: E402
import redundant_env.simulate  # noqa: E402

#: ``redundant_env.simulate`` is a module and the function the package re-exports under the same
#: name; autodoc finds names by attribute, so for the build the name is the module (the API
#: reference documents the function on the module's page).
redundant_env.simulate = sys.modules["redundant_env.simulate"]

project = "redundant-puma"
author = "The redundant-puma authors"
copyright = "2026, the redundant-puma authors"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "myst_parser",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "api/generated/*.md", "**/__pycache__"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 4
html_theme = "furo"
html_title = "redundant-puma"
html_static_path: list[str] = []

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {
    "members": True,
    "undoc-members": True,
    "ignore-module-all": True,
    "no-value": True,
}
autodoc_inherit_docstrings = False
autodoc_preserve_defaults = True
autodoc_typehints = "signature"
autodoc_member_order = "bysource"
autodoc_mock_imports: list[str] = []

nitpicky = True
#: References outside the project, not linked (no inventories offline); anything of the project's
#: own that does not resolve stays an error.
_OUTSIDE = (
    r"(numpy|np|torch|gymnasium|gym|stable_baselines3|sb3_contrib|scipy|matplotlib|PIL|numba|ray|"
    r"optuna|safetensors|rl_zoo3|pathlib|collections|typing|typing_extensions|os|io|dataclasses|"
    r"enum|abc|concurrent|multiprocessing|threading|subprocess|json|argparse|types|functools|"
    r"contextlib|random|re|datetime|builtins|importlib)(\..*)?"
)
_OURS = ("redundant_env", "baselines", "anfis")
nitpick_ignore_regex = [
    (r"py:.*", _OUTSIDE),
    (
        r"py:class",
        r"(int|float|str|bool|bytes|object|dict|list|tuple|set|frozenset|type|None|"
        r"Ellipsis|complex|slice|range|callable|iterable|optional|array|ndarray|Path|Any|"
        r"Array|NDArray|ArrayLike|DTypeLike|Callable|Sequence|Mapping|Iterable|Iterator|Tensor)",
    ),
]


def _markdown_docstrings(app, what, name, obj, options, lines):
    """An env's docstring (its class's, and its module's, which is the same text) is its spec in
    Markdown, which the env page renders: in the API reference it is a pointer to that page."""
    if not any(line.startswith("## Description") for line in lines):
        return
    spec = getattr(obj, "SPEC", None)
    version = spec.version if spec is not None else int((re.findall(r"env_v(\d)$", name) or ["0"])[0])
    lines[:] = [lines[0], "", f"Its specification: :doc:`/envs/v{version}`."]


def _literal_blocks(app, what, name, obj, options, lines):
    """Two plain-text forms of the docstrings, shown as they are written (literal blocks): a
    command's usage indented under a paragraph (reST would read a block quote, whose deeper
    continuation lines it rejects), and a Markdown pipe table."""
    out: list[str] = []
    for i, line in enumerate(lines):
        prev = [x for x in lines[:i] if x.strip()][-1:] or [""]
        starts_usage = line.startswith("    ") and i and not lines[i - 1].strip()
        if starts_usage and not prev[0].startswith((" ", "*", "-", ":", "..")) and not prev[0].endswith("::"):
            out += ["::", ""]
        table = line.startswith("|") and (not i or not lines[i - 1].startswith(("|", "    |")))
        if table and i + 1 < len(lines) and lines[i + 1].startswith("|--"):
            out += ["::", ""]
        in_table = line.startswith("|") and any(x.startswith("|--") for x in lines[max(0, i - 40) : i + 2])
        out.append("    " + line if in_table else line)
    lines[:] = out


def _google_sections(app, what, name, obj, options, lines):
    """The ``Args:``, ``Attributes:`` and ``Returns:`` sections of a class's, function's or
    module's docstring as field lists (napoleon's Google style; the attributes as ``:ivar:``,
    since autodoc lists a dataclass's fields). Not for a constant's or property's docstring,
    whose first words napoleon would take for a type."""
    from sphinx.ext.napoleon import Config, GoogleDocstring

    if what in ("data", "attribute", "property"):
        return
    config = Config(napoleon_use_ivar=True, napoleon_numpy_docstring=False, napoleon_attr_annotations=False)
    lines[:] = GoogleDocstring(lines, config, app, what, name, obj, options).lines()


def _by_suffix(app, env, node, contnode):
    """A reference by a short name (``:data:`CSTATE```, ``:func:`load_policy```) written in a
    module other than its own resolves to the one documented object of the project whose full
    name ends with it; none or several: unresolved, and the build fails."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip(".~")
    if re.fullmatch(_OUTSIDE, target):
        return None  # another package's name (nitpick_ignore_regex), never one of ours
    domain = env.get_domain("py")
    hits = [name for name in domain.objects if name == target or name.endswith("." + target)]
    if not hits and target.split(".")[0] in _OURS:  # a re-export (``redundant_env.engine.episode_scores``)
        last = target.rsplit(".", 1)[1]
        hits = [name for name in domain.objects if name.endswith("." + last)]
    for scope in (node.get("py:module"), node.get("py:class")):  # several: the nearest
        if len(hits) > 1 and scope:
            prefix = f"{node.get('py:module')}." + (
                f"{node.get('py:class')}." if scope is node.get("py:class") else ""
            )
            hits = [name for name in hits if name.startswith(prefix)] or hits
    if len(hits) != 1:
        return _defined_in(app, env, node, contnode, domain, target)
    obj = domain.objects[hits[0]]
    return domain.resolve_xref(env, node["refdoc"], app.builder, obj.objtype, hits[0], node, contnode)


def _defined_in(app, env, node, contnode, domain, target):
    """A reference to a name the API pages do not list (a module's constant, a private module)
    links to the page of the module that defines it, when that module has it; a private module
    (``engine._numpy``) counts as its package."""
    import importlib
    import importlib.util

    module = node.get("py:module") or ""
    if "." in target:
        module, target = target.rsplit(".", 1)
    if not module or "__main__" in module:
        return None
    try:
        mod = importlib.import_module(module)
    except (ImportError, SystemExit):
        return None
    found = hasattr(mod, target) or (not target.startswith("__") and _is_module(f"{module}.{target}"))
    while found and module not in domain.objects and "._" in f".{module}":
        module = module.rsplit(".", 1)[0]  # a private module: its package's page
    if not found or module not in domain.objects:
        return None
    return domain.resolve_xref(env, node["refdoc"], app.builder, "mod", module, node, contnode)


def _is_module(name: str) -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def _dataclass_defaults(app, what, name, obj, options, signature, return_annotation):
    """A dataclass field with a default factory shows as ``x: T = <factory>``, which is not
    Python: the signature parser then splits the arguments at every comma, inside ``T`` too. As
    ``x: T = ...`` it parses."""
    if signature and "<factory>" in signature:
        signature = signature.replace("<factory>", "...")
    return signature, return_annotation


def setup(app):
    app.connect("autodoc-process-docstring", _markdown_docstrings, priority=100)
    app.connect("autodoc-process-docstring", _literal_blocks, priority=200)
    app.connect("autodoc-process-docstring", _google_sections, priority=300)
    app.connect("missing-reference", _by_suffix)
    app.connect("autodoc-process-signature", _dataclass_defaults)
