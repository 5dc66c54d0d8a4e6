"""The package's modules form layers, not a circle: each imports alone in a fresh
interpreter, and no module imports one that (directly or not) imports it back, counting
imports inside functions and under ``TYPE_CHECKING`` too. ``dfm._transport`` is the floor
the scene, viewers, events and mesh jobs stand on; only the package itself imports
``dfm.client``. No server needed."""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "python_client" / "dfm"
MODULES = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__")


def _dfm_imports(path: Path) -> set:
    """Every dfm module that ``path`` imports anywhere in its source."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        out.update(n.split(".")[1] for n in names
                   if n.startswith("dfm.") and n.split(".")[1] in MODULES)
    return out


def _graph() -> dict:
    return {m: _dfm_imports(PACKAGE / f"{m}.py") - {m} for m in MODULES}


def _cycle(graph: dict):
    """A list of modules that import each other in a circle (first = last), or None."""
    done, path = set(), []

    def visit(m):
        if m in path:
            return path[path.index(m):] + [m]
        if m in done:
            return None
        path.append(m)
        for n in sorted(graph[m]):
            found = visit(n)
            if found:
                return found
        path.pop()
        done.add(m)
        return None

    for m in MODULES:
        found = visit(m)
        if found:
            return found
    return None


def test_the_module_graph_has_no_circle():
    graph = _graph()
    assert "_transport" in graph, "the transport module is missing"
    cycle = _cycle(graph)
    assert cycle is None, "modules import each other: " + " -> ".join(cycle)


def test_only_the_package_imports_the_client():
    graph = _graph()
    importers = sorted(m for m, deps in graph.items() if "client" in deps)
    assert importers == [], f"{importers} import dfm.client"
    assert "client" in _dfm_imports(PACKAGE / "__init__.py")


def test_the_transport_stands_on_stubs_and_errors_only():
    assert _graph()["_transport"] <= {"_stubs", "errors"}
    for layer in ("scene", "viewer", "events", "meshes"):
        assert "client" not in _graph()[layer]


_PROBE = """
import importlib, json, sys, types
bare = sys.argv[2] == "bare"
if bare:  # the package without its __init__, which would load every module first
    pkg = types.ModuleType("dfm")
    pkg.__path__ = [sys.argv[3]]
    sys.modules["dfm"] = pkg
importlib.import_module("dfm." + sys.argv[1])
print(json.dumps(sorted(k[4:] for k in sys.modules if k.startswith("dfm."))))
"""


def _import_alone(module: str, bare: bool) -> list:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PACKAGE.parent)] + (
        [env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    result = subprocess.run(
        [sys.executable, "-c", _PROBE, module, "bare" if bare else "package", str(PACKAGE)],
        env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, f"import dfm.{module} failed:\n{result.stderr}"
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("module", MODULES)
def test_each_module_imports_alone_in_a_fresh_interpreter(module):
    # Through the package, as users import it...
    assert module in _import_alone(module, bare=False)
    # ...and on its own: it loads only the layers below it, never the client above.
    loaded = _import_alone(module, bare=True)
    assert module in loaded
    if module != "client":
        assert "client" not in loaded, f"dfm.{module} pulls in dfm.client: {loaded}"
