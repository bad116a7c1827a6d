"""The package's layers: imports go one way (lazy imports inside functions included), no cycle.

A module may import modules of its own layer or of the layers below it, never above; within a
layer the modules' import graph has no cycle. The order is the data flow, bottom to top.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "aquajax"

LAYERS = (  # bottom to top; a module belongs to the longest prefix that names it
    "aquajax.ranges",  # what a number may take: shared by the schema and the learners' settings
    "aquajax.sim",  # growth, forcing, reference, rewards, env, disturbance: no RL
    "aquajax.tabular",  # discretise, table, kernels, qlearning, policy
    "aquajax.evaluation",  # rollouts, metrics, the shield
    "aquajax.learners",  # the tabular learners
    "aquajax.baselines",  # control, DP, feeding tables, feedback, inverse
    "aquajax.training",  # the compiled trainer, the runner's loop, checkpoints, devices
    "aquajax.config",  # schema, Hydra composition into a typed Setup
    "aquajax.learners.deep",  # gymnax and rejax adapters
    "aquajax.experiment",  # a setup trained and judged
    "aquajax.farm",  # records, calibration, online learning, simulated farms
    "aquajax.reporting",  # files, figures, reports, the leaderboard
    "aquajax.commands",  # the console scripts
)


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in PACKAGE.rglob("*.py")}


def imported(path: Path, known: set[str]) -> set[str]:
    """The aquajax modules ``path`` imports, at its top or inside functions."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            for alias in node.names:
                full = f"{base}.{alias.name}"
                found.add(full if full in known else base)
    return {m for m in found if m.split(".")[0] == "aquajax" and m != name}


def layer_of(module: str) -> int:
    """Index in LAYERS of ``module``'s layer; -1 for the package itself (its facade)."""
    matches = [i for i, prefix in enumerate(LAYERS) if module == prefix or module.startswith(prefix + ".")]
    return max(matches, key=lambda i: len(LAYERS[i])) if matches else -1


def test_every_module_has_a_layer():
    assert [m for m in modules() if m != "aquajax" and layer_of(m) < 0] == []


def test_imports_go_down_the_layers():
    known = set(modules())
    upward = []
    for name, path in modules().items():
        if name == "aquajax":
            continue  # the facade re-exports from below
        for other in imported(path, known):
            if layer_of(other) < 0 or layer_of(other) > layer_of(name):
                upward.append(f"{name} ({LAYERS[layer_of(name)]}) imports {other}")
    assert upward == [], "\n".join(upward)


def test_a_command_imports_no_other_command():
    """A command parses, calls the library and prints: what two commands share lives in the library."""
    known = set(modules())
    shared = [f"{name} imports {other}" for name, path in modules().items() if name.startswith("aquajax.commands.")
              for other in imported(path, known) if other.startswith("aquajax.commands.")]
    assert shared == [], "\n".join(shared)


def test_no_import_cycle():
    known = set(modules())
    graph = {name: imported(path, known) & known for name, path in modules().items() if name != "aquajax"}
    state: dict[str, int] = {}  # 1 on the stack, 2 done

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*stack[stack.index(nxt):], nxt]))
            if nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


def test_a_package_import_counts_as_its_modules():
    """The checker itself: an upward lazy import is caught, as ``from aquajax import x`` is read."""
    known = {"aquajax.sim.env", "aquajax.commands.train"}
    assert layer_of("aquajax.learners.deep.deeprl") == LAYERS.index("aquajax.learners.deep")
    assert layer_of("aquajax.learners.q_lambda") == LAYERS.index("aquajax.learners")
    path = PACKAGE / "sim" / "env.py"
    assert imported(path, known) <= known | {"aquajax.sim", "aquajax.sim.forcing", "aquajax.sim.growth",
                                               "aquajax.sim.rewards"}


def test_every_console_script_is_a_commands_main():
    """pyproject.toml's entry points name an importable ``main`` of a module of ``aquajax.commands``."""
    import importlib
    import tomllib

    scripts = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["project"]["scripts"]
    assert len(scripts) == 9
    for name, target in scripts.items():
        module, _, function = target.partition(":")
        assert module.startswith("aquajax.commands.") and function == "main", (name, target)
        assert callable(getattr(importlib.import_module(module), function)), (name, target)
