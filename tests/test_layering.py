"""The house's rules, read from the source (no import is executed):

* the two packages depend one way: certify at the bottom, octree on top
  (certify never imports octree, at module level or inside a function);
* no module reaches a private name (``_name``) of another: not by import, not
  by attribute (``fb._ev`` of ``from certify import fibre as fb``);
* no import cycle between modules, counting imports inside functions and the
  lazy exports of the packages (:func:`certify.lazy.attach` tables);
* no module of ours is loaded from a string (``importlib.import_module``,
  ``"module:name"`` tables) outside the few loaders listed here with their reason.
"""
import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _imports(path):
    """(line, absolute module, imported names) of every import of a file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    pkg = path.relative_to(ROOT).parts[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name, []
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[:len(pkg) - node.level + 1]
                mod = ".".join(base + ((node.module,) if node.module else ()))
            else:
                mod = node.module
            yield node.lineno, mod, [a.name for a in node.names]


def _files(pkg):
    return sorted((ROOT / pkg).rglob("*.py"))


@pytest.mark.parametrize("path", _files("certify"), ids=lambda p: p.name)
def test_certify_never_imports_octree(path):
    bad = [(line, mod) for line, mod, _ in _imports(path)
           if mod == "octree" or mod.startswith("octree.")]
    assert not bad, f"{path.name} imports octree at lines {bad}"


def _private(mod, names):
    parts = mod.split(".")
    if parts[0] != "certify":
        return []
    out = [mod] if any(p.startswith("_") for p in parts[1:]) else []
    return out + [f"{mod}.{n}" for n in names if n.startswith("_")]


@pytest.mark.parametrize("path", _files("octree"), ids=lambda p: p.name)
def test_octree_uses_only_public_certify_names(path):
    bad = [(line, name) for line, mod, names in _imports(path)
           for name in _private(mod, names)]
    assert not bad, f"{path.name} imports private certify names: {bad}"


def test_the_checks_see_a_violation(tmp_path):
    # the walk reaches imports inside functions and resolves relative ones
    probe = tmp_path / "certify" / "probe.py"
    probe.parent.mkdir()
    probe.write_text("def f():\n    from octree.maps import Map\n"
                     "    from ._x import y\n    from .maps import _split\n")
    global ROOT
    root, ROOT = ROOT, tmp_path
    try:
        found = list(_imports(probe))
    finally:
        ROOT = root
    assert [(mod, names) for _, mod, names in found] == [
        ("octree.maps", ["Map"]), ("certify._x", ["y"]), ("certify.maps", ["_split"])]
    assert _private("certify._x", ["y"]) == ["certify._x"]
    assert _private("certify.maps", ["_split"]) == ["certify.maps._split"]
    assert _private("octree.maps", ["_x"]) == []


def test_importing_certify_does_not_load_octree():
    code = ("import certify, sys; "
            "assert not any(m == 'octree' or m.startswith('octree.') for m in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr


# --- the module graph: imports anywhere in a file, and the lazy exports -------
PACKAGES = ("octree", "certify")


def _module_name(path, root):
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules(root):
    return {_module_name(p, root): p for pkg in PACKAGES for p in sorted((root / pkg).rglob("*.py"))}


def _lazy_exports(tree, name):
    """Targets of ``attach(__name__, {...})`` in a package ``__init__``:
    ``".sub.attr"`` relative to the package, or absolute ``"pkg.mod.attr"``."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict) and node.values and all(
                isinstance(v, ast.Constant) and isinstance(v.value, str) for v in node.values):
            for v in node.values:
                where = v.value.rpartition(".")[0]
                out.append(name + where if where.startswith(".") else where)
    return out


def _graph(root):
    """``{module: {module it imports: first line}}`` over both packages. An
    import of a package's attribute (``from octree import build_map``) is an
    edge to the package; an import of a module (``from . import fibre``) to it."""
    mods = _modules(root)
    graph = {m: {} for m in mods}

    def target(name):
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name

    for m, path in mods.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        pkg = m if path.name == "__init__.py" else m.rpartition(".")[0]
        found = []
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found += [(node.lineno, a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")[:len(pkg.split(".")) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module
                for a in node.names:
                    sub = f"{mod}.{a.name}"
                    found.append((node.lineno, sub if sub in mods else mod))
        if path.name == "__init__.py":
            found += [(0, t) for t in _lazy_exports(tree, m)]
        for line, name in found:
            t = target(name)
            if t and t != m and t.split(".")[0] in PACKAGES:
                graph[m].setdefault(t, line)
    return graph


def cycles(graph):
    """The strongly connected components of more than one module (Tarjan),
    each sorted: every import cycle of the graph."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def test_no_import_cycle():
    graph = _graph(ROOT)
    found = cycles(graph)
    described = [" <-> ".join(c) + ": " + "; ".join(
        f"{a} -> {b} (line {graph[a][b]})" for a in c for b in graph[a] if b in c)
        for c in found]
    assert not found, "import cycles:\n" + "\n".join(described)


def test_the_cycle_check_sees_cycles(tmp_path):
    # a module-level import one way, a function-level import back, and a cycle
    # through a package's lazy export table
    pkg = tmp_path / "octree"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "from certify.lazy import attach\n"
        "__getattr__, __dir__ = attach(__name__, {'f': '.c.f'})\n")
    (pkg / "a.py").write_text("from .b import g\n")
    (pkg / "b.py").write_text("def g():\n    from octree.a import x\n")
    (pkg / "c.py").write_text("from octree import f\n")
    (pkg / "d.py").write_text("from . import a\n")
    (tmp_path / "certify").mkdir()
    assert cycles(_graph(tmp_path)) == [["octree", "octree.c"], ["octree.a", "octree.b"]]


# --- private names across modules ----------------------------------------------
def _private_uses(path, root, mods):
    """(line, text) of every private name of another of our modules that a file
    reaches: ``from m import _x``, ``import pkg._m``, ``alias._x`` where
    ``alias`` is one of our modules bound by an import."""
    tree = ast.parse(path.read_text(), filename=str(path))
    me = _module_name(path, root)
    pkg = me if path.name == "__init__.py" else me.rpartition(".")[0]
    aliases, out = {}, []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] in PACKAGES:
                    if any(p.startswith("_") and p != "__init__" for p in a.name.split(".")):
                        out.append((node.lineno, a.name))
                    if a.asname:
                        aliases[a.asname] = a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[:len(pkg.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] not in PACKAGES:
                continue
            for a in node.names:
                full = f"{mod}.{a.name}"
                if full in mods:
                    aliases[a.asname or a.name] = full
                if a.name.startswith("_") and not a.name.startswith("__") and mod != me:
                    out.append((node.lineno, full))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases and node.attr.startswith("_")
                and not node.attr.startswith("__") and aliases[node.value.id] != me):
            out.append((node.lineno, f"{aliases[node.value.id]}.{node.attr}"))
    return sorted(set(out))


def test_no_private_name_of_another_module():
    mods = _modules(ROOT)
    bad = {str(p.relative_to(ROOT)): u for p in mods.values() if (u := _private_uses(p, ROOT, mods))}
    assert not bad, f"private names reached across modules: {bad}"


def test_the_private_check_sees_attribute_access(tmp_path):
    pkg = tmp_path / "certify"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "fibre.py").write_text("def _ev():\n    pass\n")
    probe = pkg / "probe.py"
    probe.write_text("from . import fibre as fb\nimport certify.fibre as f2\n"
                     "from .fibre import _ev\n"
                     "def f():\n    return fb._ev, f2._ev, fb.__doc__\n")
    mods = _modules(tmp_path)
    assert _private_uses(probe, tmp_path, mods) == [
        (3, "certify.fibre._ev"), (5, "certify.fibre._ev")]


# --- loads by string --------------------------------------------------------------
#: the places that may load a module from a name, and why (anything else fails)
LOADERS = {
    ("certify/lazy.py", "attach"): "PEP 562 lazy exports of the two packages; their "
                                   "tables are edges of the module graph above",
    ("octree/export.py", "require"): "the optional extras (meshio), third-party",
    ("certify/codegen.py", "_import"): "generated kernels from the cache folder, "
                                              "not modules of the packages",
}
_LOADS = {"import_module", "__import__", "spec_from_file_location"}
_KERNEL_REF = re.compile(r"^(octree|certify)(\.\w+)+:\w+$")


def _string_loads(path, root):
    tree = ast.parse(path.read_text(), filename=str(path))
    rel = str(path.relative_to(root))
    out = []

    def walk(node, func):
        for child in ast.iter_child_nodes(node):
            f = (child.name if func is None and isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
                 else func)   # the outermost function: a loader's inner hooks are its own
            if isinstance(child, ast.Call):
                name = getattr(child.func, "attr", getattr(child.func, "id", None))
                if name in _LOADS and (rel, func) not in LOADERS:
                    out.append((child.lineno, name))
            if (isinstance(child, ast.Constant) and isinstance(child.value, str)
                    and _KERNEL_REF.match(child.value)):
                out.append((child.lineno, child.value))
            walk(child, f)

    walk(tree, None)
    return out


def test_no_module_of_ours_loaded_from_a_string():
    bad = {str(p.relative_to(ROOT)): u for p in _modules(ROOT).values()
           if (u := _string_loads(p, ROOT))}
    assert not bad, f"loads by string outside {sorted(LOADERS)}: {bad}"


def test_the_loaders_listed_exist():
    for (rel, func), why in LOADERS.items():
        tree = ast.parse((ROOT / rel).read_text())
        assert any(isinstance(n, ast.FunctionDef) and n.name == func for n in ast.walk(tree)), \
            (rel, func, why)


def test_the_string_check_sees_loads(tmp_path):
    pkg = tmp_path / "octree"
    pkg.mkdir()
    probe = pkg / "probe.py"
    probe.write_text("import importlib\ndef f():\n"
                     "    importlib.import_module('octree.generic')\n"
                     "    return 'octree.generic:_classify'\n")
    assert _string_loads(probe, tmp_path) == [(3, "import_module"),
                                              (4, "octree.generic:_classify")]


def test_the_layout_page_lists_every_module():
    """docs/layout.md names each module file of both packages, and nothing else."""
    text = (ROOT / "docs" / "layout.md").read_text()
    named = set(re.findall(r"`((?:octree|certify)/[\w/]+\.py)`", text))
    files = {str(p.relative_to(ROOT)) for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}
    assert not files - named, f"modules missing from docs/layout.md: {sorted(files - named)}"
    assert not named - files, f"docs/layout.md names no such module: {sorted(named - files)}"
