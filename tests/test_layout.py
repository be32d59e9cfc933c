"""The architecture as the code has it: no import circle in ``studio/`` (lazy imports inside
functions count; imports only for the type checker do not), the planner core imports neither
FastAPI nor viser (the shells ``api/`` and ``viewer/`` do), no module over 400 lines, and no
module writes the process environment."""

from __future__ import annotations

import ast
from pathlib import Path

STUDIO = Path(__file__).resolve().parent.parent / "studio"


def _modules() -> dict[str, Path]:
    out = {}
    for f in STUDIO.rglob("*.py"):
        parts = list(f.relative_to(STUDIO.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _imports(mod: str, f: Path):
    """(imported module name, node) for every import of ``f``, outside ``if TYPE_CHECKING:`` blocks."""
    tree = ast.parse(f.read_text())
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for b in node.body for n in ast.walk(b))
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if f.name == "__init__.py" else mod.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)] + ([node.module] if node.module else [])
                name = ".".join(base)
            else:
                name = node.module or ""
            for a in node.names:
                yield f"{name}.{a.name}", name
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, a.name


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    g: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        for full, base in _imports(m, f):
            target = full if full in mods else base if base in mods else None
            if target and target != m:
                g[m].add(target)
    return g


def _cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iteratively)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in g:
        if root in index:
            continue
        work = [(root, iter(sorted(g[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(g[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return out


def test_the_cycle_finder_finds_a_planted_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle_in_studio():
    assert _cycles(_graph()) == []


def test_the_core_imports_neither_fastapi_nor_viser():
    mods = _modules()
    bad = [(m, full) for m, f in mods.items() if not m.startswith(("studio.api", "studio.viewer"))
           for full, _ in _imports(m, f) if full.split(".")[0] in ("fastapi", "viser", "starlette", "uvicorn")]
    # the launcher and the CLI start the servers: they may name the shells, but only lazily, inside functions
    allowed = {"studio.serving.launch", "studio.cli.serve"}
    assert [b for b in bad if b[0] not in allowed] == []


def test_no_module_is_over_400_lines():
    long = {m: len(f.read_text().splitlines()) for m, f in _modules().items()}
    assert {m: n for m, n in long.items() if n > 400} == {}


def test_no_module_hands_settings_down_through_the_environment():
    """The workspace and the settings are passed in, never written to ``os.environ`` for code deeper
    down to read (``HSTUDIO_*``); allocator and thread settings for the process itself may be."""
    writes = []
    for m, f in _modules().items():
        for node in ast.walk(ast.parse(f.read_text())):
            target = None
            if isinstance(node, ast.Assign):
                target = node.targets[0]
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                    node.func.attr in ("setdefault", "pop", "update", "__setitem__") and \
                    ast.unparse(node.func.value) == "os.environ":
                writes.append(f"{m}: {ast.unparse(node)}")
            if isinstance(target, ast.Subscript) and ast.unparse(target.value) == "os.environ":
                writes.append(f"{m}: {ast.unparse(node)}")
    assert [w for w in writes if "HSTUDIO" in w] == []
