"""The package's import graph: no cycles, and no import from a lower layer up to a higher one.

Every ``import`` counts, at module level or inside a function (a lazy import is still a
dependency); only those under ``if TYPE_CHECKING:`` (annotations) do not. The layers are drawn in
docs/architecture.md; tests and scripts stand above all of them.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).parents[1]

#: Lowest first; a module may import from its own layer's other packages and from layers below.
LAYERS = (
    ("mm_phri_env.exceptions",),
    ("mm_phri_env._validation",),
    ("mm_phri_env.kinematics", "mm_phri_env.control", "mm_phri_env.rewards",
     "mm_phri_env.rendering"),
    ("mm_phri_env.redundancy", "mm_phri_env.sim", "mm_phri_env.tasks"),
    ("mm_phri_env.envs", "mm_phri_env"),  # the package's __init__ registers the envs
    ("mm_phri_env.episode_log", "agents"),
    ("mm_phri_env.metrics",),
    ("mm_phri_env.study", "mm_phri_env.paper", "mm_phri_env.guide"),
)


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in ("mm_phri_env", "agents"):
        for p in (ROOT / pkg).rglob("*.py"):
            parts = p.relative_to(ROOT).with_suffix("").parts
            mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return mods


def _imports(name: str, path: Path, mods: dict[str, Path]) -> set[str]:
    """The package modules ``name`` imports (not its own ancestors, not TYPE_CHECKING ones)."""
    is_pkg = path.name == "__init__.py"
    found: set[str] = set()

    def owner(dotted: str) -> str | None:
        while dotted and dotted not in mods:
            dotted = dotted.rpartition(".")[0]
        return dotted or None

    def walk(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                for sub in child.orelse:
                    walk(sub)
                continue
            if isinstance(child, ast.Import):
                targets = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    here = name.split(".") if is_pkg else name.split(".")[:-1]
                    up = here[: len(here) - child.level + 1]
                    base = ".".join([*up, base] if base else up)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                           for a in child.names]
            else:
                walk(child)
                continue
            for t in targets:
                o = owner(t)
                if o and o != name and not name.startswith(o + "."):
                    found.add(o)

    walk(ast.parse(path.read_text(encoding="utf-8")))
    return found


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {m: _imports(m, p, mods) for m, p in mods.items()}


def _layer(module: str) -> int:
    best, depth = None, -1
    for i, layer in enumerate(LAYERS):
        for prefix in layer:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > depth:
                best, depth = i, len(prefix)
    assert best is not None, f"{module} is in no layer: add it to LAYERS and docs/architecture.md"
    return best


def test_the_graph_sees_lazy_imports_and_ignores_annotations():
    g = _graph()
    assert "mm_phri_env.redundancy.base" in g["mm_phri_env.redundancy.presets"]
    # agents.limb imports agents.human lazily (inside check_limb_args) and for annotations
    assert "agents.human" in g["agents.limb"]
    assert "mm_phri_env.envs.base" not in g["mm_phri_env.envs.engine"]  # annotations only


def test_no_import_cycles():
    g = _graph()
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for n in sorted(g[m]):
            assert state.get(n) != 1, "import cycle: " + " -> ".join([*path[path.index(n):], n])
            if n not in state:
                visit(n)
        path.pop()
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m)


def test_no_import_reaches_up_a_layer():
    g = _graph()
    upward = sorted(f"{a} (layer {_layer(a)}) imports {b} (layer {_layer(b)})"
                    for a, targets in g.items() for b in targets if _layer(b) > _layer(a))
    assert not upward, "\n".join(upward)
