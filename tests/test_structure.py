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
