"""Rewrite each dvc.yaml stage's code deps as exactly the project files its command imports
(what tests/test_params.py checks). Run after changing imports:

    .venv/bin/python scripts/dvc_deps.py
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NO_OUTPUT_EFFECT = {"wmhri/console.py", "wmhri/errors.py", "wmhri/__init__.py"}


def imports(path: Path) -> set[Path]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            file = ROOT / (name.replace(".", "/") + ".py")
            package = ROOT / name.replace(".", "/") / "__init__.py"
            for f in (file, package):
                if name.split(".")[0] in ("wmhri", "stages") and f.is_file():
                    found.add(f)
    return found


def closure(stage_file: Path) -> list[str]:
    seen, todo = set(), [stage_file]
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(imports(p))
    names = {str(p.relative_to(ROOT)) for p in seen}
    return sorted(names - NO_OUTPUT_EFFECT - {"stages/__init__.py"})


def main() -> None:
    lines, out, command, i = (ROOT / "dvc.yaml").read_text().split("\n"), [], None, 0
    while i < len(lines):
        line = lines[i]
        found = re.search(r"wmhri ([a-z-]+)", line)
        if found and ("cmd:" in line or line.strip().startswith("wmhri")):
            command = found.group(1).replace("-", "_")
        out.append(line)
        i += 1
        if line.strip() != "deps:":
            continue
        indent = line[: len(line) - len(line.lstrip())] + "  - "
        items = []
        while i < len(lines) and lines[i].startswith(indent):
            items.append(lines[i][len(indent) :])
            i += 1
        data = [x for x in items if not x.startswith(("wmhri/", "stages/"))]
        out += [indent + x for x in data + closure(ROOT / "stages" / f"{command}.py")]
    (ROOT / "dvc.yaml").write_text("\n".join(out))


if __name__ == "__main__":
    main()
