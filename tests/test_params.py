"""params.yaml is the single source of values: every CLI default must agree with it."""

from pathlib import Path

import pytest
import yaml
from typer.main import get_command

from wmhri.cli import app
from wmhri.imagination import SOURCE_DEFAULTS

ROOT = Path(__file__).resolve().parents[1]
PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())
SECTIONS = {
    "generate-images": "images",
    "train-vae": "vae",
    "collect": "collect",
    "train-mdn": "mdn",
    "train-controller": "controller",
    "dream": "dream",
    "evaluate": "evaluate",
}


def _defaults(command: str) -> dict:
    cmd = get_command(app).commands[command]
    return {p.name: p.default for p in cmd.params}


@pytest.mark.parametrize("command, section", SECTIONS.items())
def test_cli_defaults_equal_params_yaml(command, section):
    defaults = _defaults(command)
    for key, value in PARAMS[section].items():
        if key == "sources":
            continue
        assert key in defaults, f"params.yaml {section}.{key} is no option of {command}"
        assert defaults[key] == value, f"{command} --{key}: {defaults[key]} != {value}"
    if section != "evaluate":  # evaluation seeds its runs apart from training
        assert defaults["seed"] == PARAMS["seed"]


def test_per_source_defaults_equal_params_yaml():
    sources = PARAMS["controller"]["sources"]
    assert set(sources) == set(SOURCE_DEFAULTS)
    for name, d in SOURCE_DEFAULTS.items():
        assert sources[name]["episodes"] == d.episodes
        assert sources[name]["epsilon_decay"] == d.epsilon_decay
        assert sources[name]["replay_ratio"] == d.replay_ratio
        assert sources[name]["epsilon_end"] == d.epsilon_end


def test_dvc_yaml_passes_every_param():
    dvc = (ROOT / "dvc.yaml").read_text()
    for section, values in PARAMS.items():
        for key in values if isinstance(values, dict) else []:
            needle = (
                "foreach: ${controller.sources}" if key == "sources" else f"${{{section}.{key}}}"
            )
            assert needle in dvc, f"{section}.{key} not passed in dvc.yaml"
    for key in ("episodes", "epsilon_decay", "replay_ratio", "epsilon_end", "needs"):
        assert f"${{item.{key}}}" in dvc


def _imports(path: Path) -> set[Path]:
    """Project files that `path` imports directly (wmhri.* and stages.*)."""
    import ast

    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            if name.split(".")[0] in ("wmhri", "stages"):
                file = ROOT / (name.replace(".", "/") + ".py")
                if file.is_file():
                    found.add(file)
    return found


def _closure(path: Path) -> set[Path]:
    seen, todo = set(), [path]
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(_imports(p))
    return seen


# Modules that cannot change a stage's outputs: terminal display, error messages, and the
# package's __init__ (its version changes only with code that is listed anyway).
NO_OUTPUT_EFFECT = {ROOT / "wmhri" / n for n in ("console.py", "errors.py", "__init__.py")}


def test_every_stage_lists_the_code_it_runs_as_deps():
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    problems = []
    for name, stage in stages.items():
        body = stage.get("do", stage)
        command = body["cmd"].split()[1].replace("-", "_")
        code = _closure(ROOT / "stages" / f"{command}.py") - NO_OUTPUT_EFFECT
        deps = {ROOT / d for d in body["deps"]}
        missing = sorted(str(p.relative_to(ROOT)) for p in code - deps)
        if missing:
            problems.append(f"{name}: {missing}")
    assert not problems, f"dvc.yaml stages run code they do not list as deps: {problems}"
