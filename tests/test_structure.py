"""What keeps the code's shape: one owner of the run folder's formats, small engine functions,
few positional parameters (the house style, checked on the source)."""

import ast
from pathlib import Path

import clpr

SOURCE = Path(clpr.__file__).parent
RUN_FOLDER_FILES = ("recall_matrix.json", "metrics.json", "scalars.csv", "steps.json",
                    "learning_curve.csv", "versions.json", "last.pt")  # fmt: skip


def _functions(root: Path):
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield path.relative_to(SOURCE.parent), node


def test_the_run_folders_file_names_are_spelled_in_one_module():
    spelled = {}
    for path in sorted(SOURCE.rglob("*.py")):
        text = path.read_text()
        for name in RUN_FOLDER_FILES:
            if f'"{name}"' in text or f"'{name}'" in text:
                spelled.setdefault(name, []).append(str(path.relative_to(SOURCE.parent)))
    assert spelled and all(where == ["clpr/run/folder.py"] for where in spelled.values()), spelled


def test_no_engine_function_is_longer_than_60_lines():
    long = []
    for path, node in _functions(SOURCE / "engine"):
        lines = node.end_lineno - node.lineno + 1
        if lines > 60:
            long.append(f"{path}:{node.lineno} {node.name} ({lines} lines)")
    assert not long, long


def test_no_function_takes_more_than_6_positional_parameters():
    many = []
    for path, node in _functions(SOURCE):
        names = [a.arg for a in node.args.posonlyargs + node.args.args]
        names = [n for n in names if n not in ("self", "cls")]
        if len(names) > 6:
            many.append(f"{path}:{node.lineno} {node.name} ({len(names)})")
    assert not many, many


def _imports() -> dict[str, set[str]]:
    """Module -> the clpr modules it imports, at its top or inside a function."""
    modules = {}
    for path in sorted(SOURCE.rglob("*.py")):
        name = ".".join(path.relative_to(SOURCE.parent).with_suffix("").parts)
        modules[name.removesuffix(".__init__")] = path

    def owner(target: str) -> str:
        while target not in modules and "." in target:
            target = target.rsplit(".", 1)[0]
        return target if target in modules else ""

    graph = {name: set() for name in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                targets = [f"{node.module}.{a.name}" for a in node.names] or [node.module]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            found = {owner(t) for t in targets if t.startswith("clpr")}
            graph[name] |= {t for t in found if t and t != name}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str]:
    """One cycle of the graph (as a path that returns to its start), or []."""
    state, path = {}, []

    def visit(node: str) -> list[str]:
        state[node] = "open"
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        state[node] = "done"
        path.pop()
        return []

    for start in sorted(graph):
        if start not in state and (found := visit(start)):
            return found
    return []


def test_no_import_cycle_between_clpr_modules_or_packages():
    modules = _imports()
    assert not _cycle(modules), " -> ".join(_cycle(modules))
    packages: dict[str, set[str]] = {}
    for name, targets in modules.items():
        outer = ".".join(name.split(".")[:2])
        packages.setdefault(outer, set()).update(
            ".".join(t.split(".")[:2]) for t in targets if ".".join(t.split(".")[:2]) != outer
        )
    assert not _cycle(packages), " -> ".join(_cycle(packages))  # e.g. sweep <-> results


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) == []


def test_no_command_function_is_over_40_lines():
    """The CLI stays thin: a command parses, calls the core and prints (helpers do the rest)."""
    tree = ast.parse((Path(clpr.__file__).parent / "cli.py").read_text())
    long = [f"{n.name} ({n.end_lineno - n.lineno + 1})" for n in tree.body
            if isinstance(n, ast.FunctionDef) and n.end_lineno - n.lineno + 1 > 40]  # fmt: skip
    assert not long, long
