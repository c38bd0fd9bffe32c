"""The package's shape: layers import only layers below them, domains never each other, no
import circles, and the numpy-only planning layer knows no Drake.

An import edge is every way a module makes another one run: an ``import`` or ``from ... import``
statement anywhere in the file (module level or inside a function), an ``importlib.import_module``
or ``__import__`` call with a string literal, and the package ``__init__`` files each of these
runs first (``import a.b.c`` runs ``a/__init__.py`` and ``a/b/__init__.py``). There is no
exception for any module: the commands (:mod:`ipd_drake.commands`) sit below the domains, the
registry above them, and the command line (:mod:`ipd_drake.cli`) on top.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections import defaultdict

import pytest
from testing_paths import REPO

PACKAGE = REPO / "ipd_drake"
# Rank of each layer; a module may import modules of its own rank or lower. "core" is the
# package's root modules (ipd_drake/__init__.py, atomic.py, resources.py).
RANKS = {"core": 0, "planning": 1, "manifolds": 2, "lfd": 3, "robots": 4, "omega": 5,
         "sequencing": 6, "trajectories": 6.5, "evaluation": 7, "viz": 8, "recording": 8.2,
         "commands": 8.5, "domains": 9, "registry": 9.5, "cli": 10}
REGISTRY = "ipd_drake.domains.registry"
IMPORT_FUNCTIONS = {"import_module", "__import__"}  # importlib.import_module, builtins


def module_name(path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}
PACKAGES = {module_name(p) for p in PACKAGE.rglob("__init__.py")}


def layer(module: str) -> str:
    if module == REGISTRY:
        return "registry"
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and f"ipd_drake.{parts[1]}" in PACKAGES else "core"


def domain_of(module: str) -> str | None:
    """The domain folder a module is in (None for the registry and the layers)."""
    parts = module.split(".")
    if len(parts) > 2 and parts[1] == "domains" and f"ipd_drake.domains.{parts[2]}" in PACKAGES:
        return parts[2]
    return None


def ancestors(module: str) -> list[str]:
    """The packages whose ``__init__`` runs before ``module`` (outermost first)."""
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def imported_names(source: str, module: str) -> set[str]:
    """Every dotted name ``source`` (the text of ``module``) imports, by statement or by an
    import function called with a string literal."""
    tree = ast.parse(source)
    package = module if module in PACKAGES else module.rsplit(".", 1)[0]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the module's package up level - 1 packages
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Call) and node.args:
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            first = node.args[0]
            if (called in IMPORT_FUNCTIONS and isinstance(first, ast.Constant)
                    and isinstance(first.value, str)):
                names.add(first.value)
    return names


def edges(source: str, module: str, modules=MODULES) -> set[str]:
    """The ipd_drake modules importing ``module`` (with text ``source``) makes run, beyond the
    packages that ran before it: each imported module and the package inits on its way."""
    found = set()
    for name in imported_names(source, module):
        if not name.startswith("ipd_drake"):
            continue
        while name not in modules and "." in name:  # an attribute, not a module
            name = name.rsplit(".", 1)[0]
        if name in modules:
            found.update([a for a in ancestors(name) if a in modules] + [name])
    return found - set(ancestors(module)) - {module}


GRAPH = {m: edges(p.read_text(encoding="utf-8"), m) for m, p in MODULES.items()}


def upward_edges(graph, layer_of=layer) -> list[str]:
    return [f"{module} ({layer_of(module)}) imports {other} ({layer_of(other)})"
            for module, imported in sorted(graph.items()) for other in sorted(imported)
            if RANKS[layer_of(other)] > RANKS[layer_of(module)]]


def test_every_package_is_a_ranked_layer():
    unranked = sorted({layer(m) for m in MODULES} - set(RANKS))
    assert not unranked, f"give these layers a rank in RANKS: {unranked}"


def test_layers_import_only_layers_below():
    violations = upward_edges(GRAPH)
    assert not violations, "\n".join(violations)


def test_no_domain_imports_another():
    violations = [f"{m} imports {o}" for m, imported in GRAPH.items() for o in imported
                  if domain_of(m) and domain_of(o) and domain_of(m) != domain_of(o)]
    assert not violations, "\n".join(violations)


def test_the_registry_imports_only_the_entries():
    beyond = sorted(o for o in GRAPH[REGISTRY] if domain_of(o) and not o.endswith(".entry")
                    and o not in PACKAGES)
    assert not beyond, f"the registry imports more of a domain than its entry: {beyond}"
    listed = {domain_of(o) for o in GRAPH[REGISTRY] if o.endswith(".entry")}
    folders = {domain_of(p) for p in PACKAGES if domain_of(p)}
    assert listed == folders, f"domain folders not in the registry: {folders - listed}"


def test_no_import_circles():
    colour: dict[str, int] = defaultdict(int)  # 0 new, 1 on the stack, 2 done
    stack: list[str] = []
    circles = []

    def visit(node: str) -> None:
        colour[node] = 1
        stack.append(node)
        for nxt in sorted(GRAPH[node]):
            if colour[nxt] == 1:
                circles.append(" -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif colour[nxt] == 0:
                visit(nxt)
        stack.pop()
        colour[node] = 2

    for module in sorted(GRAPH):
        if colour[module] == 0:
            visit(module)
    assert not circles, "\n".join(circles)


def test_planning_knows_no_drake():
    for module, path in MODULES.items():
        if layer(module) == "planning":
            text = path.read_text(encoding="utf-8")
            assert "pydrake" not in text, f"{module} mentions pydrake"


def test_the_rule_checker_sees_violations():
    """The walk resolves 'from package import module', nested imports, import functions with
    a literal and package inits; an upward edge through any of them is a violation."""
    assert "ipd_drake.robots.sawyer" in GRAPH["ipd_drake.domains.pouring.problem"]
    assert any(o.startswith("ipd_drake.domains.planar.")
               for o in GRAPH["ipd_drake.domains.planar.entry"])
    here = "ipd_drake.evaluation.metrics"
    cases = {
        "import_module": ("import importlib\n"
                          "def f():\n    importlib.import_module('ipd_drake.cli')\n"),
        "from importlib": ("from importlib import import_module\n"
                           "M = import_module('ipd_drake.domains.planar.world')\n"),
        "__import__": "def f():\n    __import__('ipd_drake.commands.common')\n",
        "relative": "from ..viz import meshcat\n",
    }
    for what, source in cases.items():
        found = edges(source, here)
        assert upward_edges({here: found}), f"{what}: no violation seen in {sorted(found)}"
    # The hidden edge of the former layout: a domain's commands imported cli.common (a module
    # ranked below the domains), which runs cli/__init__.py (the top layer) first.
    old = {"ipd_drake", "ipd_drake.cli", "ipd_drake.cli.common", "ipd_drake.domains",
           "ipd_drake.domains.planar", "ipd_drake.domains.planar.cli"}
    found = edges("from ipd_drake.cli.common import say\n", "ipd_drake.domains.planar.cli",
                  modules=old)
    assert found == {"ipd_drake.cli", "ipd_drake.cli.common"}
    assert upward_edges({"ipd_drake.domains.planar.cli": found},
                        lambda m: "commands" if m == "ipd_drake.cli.common" else layer(m)) == [
        "ipd_drake.domains.planar.cli (domains) imports ipd_drake.cli (cli)"]
    found = edges("import ipd_drake.domains.planar.world\n", "ipd_drake.cli")
    assert {"ipd_drake.domains", "ipd_drake.domains.planar",
            "ipd_drake.domains.planar.world"} <= found
    # A string that is not an import, and the module's own packages, are no edges.
    assert edges("X = 'ipd_drake.cli'\nprint('ipd_drake.cli')\n", here) == set()
    assert edges("from ipd_drake.evaluation import config\n", here) == {
        "ipd_drake.evaluation.config"}


def _loaded_after(code: str, prefix: str = "ipd_drake") -> list[str]:
    code += ("\nimport sys\n"
             f"print('\\n'.join(sorted(m for m in sys.modules if m.startswith({prefix!r}))))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, cwd=REPO).stdout.split()


@pytest.mark.parametrize("domain, others", [
    ("pouring", ("planar", "biased_sampling", "handover")),
    ("planar", ("pouring", "biased_sampling", "handover")),
    ("biased_sampling", ("planar", "pouring", "handover")),
    ("handover", ("planar", "pouring", "biased_sampling")),
])
def test_importing_a_domain_loads_no_other_domain(domain, others):
    main = "sampling_study" if domain == "biased_sampling" else "experiment"
    out = _loaded_after(f"import ipd_drake.domains.{domain}.{main}, "
                        f"ipd_drake.domains.{domain}.cli")
    assert any(m.startswith(f"ipd_drake.domains.{domain}.") for m in out)
    for other in others:
        assert not any(m.startswith(f"ipd_drake.domains.{other}") for m in out), out
    assert REGISTRY not in out and "ipd_drake.cli" not in out


def _light(module: str) -> bool:
    return (domain_of(module) is None or module in PACKAGES or module.endswith(".entry"))


@pytest.mark.parametrize("code", [
    "from ipd_drake.cli import build_parser; build_parser()",
    "from ipd_drake.cli import main; main(['--help'])",
    "from ipd_drake.cli import main; main(['evaluate', '--help'])",
])
def test_the_parser_loads_no_domain(code):
    """``ipd-drake --help`` and building the parser load the domains' entries only."""
    out = _loaded_after("import contextlib, io\nwith contextlib.redirect_stdout(io.StringIO()):\n"
                        + "".join(f"    {line}\n" for line in code.splitlines()))
    assert REGISTRY in out
    heavy = [m for m in out if not _light(m)]
    assert not heavy, f"loaded with the parser: {heavy}"


def test_the_parser_loads_neither_drake_nor_scikit_learn():
    """``ipd-drake --help`` answers without importing pydrake or scikit-learn (seconds each)."""
    code = ("import contextlib, io\nfrom ipd_drake.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n        main(['--help'])\n    except SystemExit:\n        pass\n")
    for heavy in ("pydrake", "sklearn"):
        assert not _loaded_after(code, heavy), f"ipd-drake --help imports {heavy}"


def test_a_commands_help_loads_its_domain_only():
    out = _loaded_after("import contextlib, io\n"
                        "from ipd_drake.cli import main\n"
                        "with contextlib.redirect_stdout(io.StringIO()):\n"
                        "    main(['evaluate', 'planar', '--help'])\n")
    assert "ipd_drake.domains.planar.experiment" in out
    assert all(_light(m) or domain_of(m) == "planar" for m in out), out
