"""params.yaml is the single source of values: every CLI default must agree with it."""

from pathlib import Path

import pytest
import yaml
from typer.main import get_command

from wmhri import artefacts
from wmhri.cli import app
from wmhri.learn import Settings
from wmhri.sources import SOURCE_DEFAULTS

ROOT = Path(__file__).resolve().parents[1]
PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())
SECTIONS = {  # report's only key, its targets, is read from params.yaml by the command itself
    "generate-images": "images",
    "train-vae": "vae",
    "collect": "collect",
    "train-mdn": "mdn",
    "train-controller": "controller",
    "dream": "dream",
    "evaluate": "evaluate",
    "iterate": "iterate",
}


def _defaults(command: str) -> dict:
    cmd = get_command(app).commands[command]
    return {p.name: p.default for p in cmd.params}


@pytest.mark.parametrize("command, section", SECTIONS.items())
def test_cli_defaults_equal_params_yaml(command, section):
    defaults = _defaults(command)
    for key, value in PARAMS[section].items():
        # test_seed: the test bank's --seed; rounds: a stage per entry, each its --rounds;
        # transitions: train-mdn's input, given in dvc.yaml (the CLI's default is collect's)
        if key in ("sources", "test_seed", "rounds", "transitions"):
            continue
        assert key in defaults, f"params.yaml {section}.{key} is no option of {command}"
        if (section, key) == ("controller", "input_noise"):  # likewise (a dream's is 0)
            assert defaults[key] is None
            for source in ("real", "mixed", "baseline"):
                assert Settings(source=source).resolved().input_noise == value, source
            continue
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
        for key in ("imagine_until", "optimism", "optimism_where", "explore"):  # not all have
            assert sources[name].get(key, getattr(d, key)) == getattr(d, key), (name, key)
    assert set(sources["mixed"]) >= {"imagine_until", "optimism", "optimism_where", "explore"}
    for name in ("real", "baseline"):  # the sources with real steps say how they explore
        assert sources[name]["explore"] == SOURCE_DEFAULTS[name].explore
        assert Settings(source=name).resolved().explore == sources[name]["explore"]
    assert "explore" not in sources["dream"] and SOURCE_DEFAULTS["dream"].explore == "uniform"


def _stages() -> dict:
    return yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]


def test_dvc_yaml_passes_every_param():
    """Each key reaches its stage: in the command line, or (train-controller, which reads
    params.yaml itself through --params) in the stage's params, so DVC reruns on a change."""
    dvc = (ROOT / "dvc.yaml").read_text()
    for section, values in PARAMS.items():
        if section in ("controller", "evaluate", "report") or not isinstance(values, dict):
            continue
        for key in values:
            assert f"${{{section}.{key}}}" in dvc, f"{section}.{key} not passed in dvc.yaml"
    stages = _stages()
    for name in ("train-controller", "train-controller-real", "train-controller-dream"):
        listed = set(stages[name]["params"])
        assert "--params params.yaml" in stages[name]["cmd"]
        for key in PARAMS["controller"]:
            if key != "sources":
                assert f"controller.{key}" in listed, f"{name} does not track controller.{key}"
    assert "controller.sources.${item.source}" in stages["train-controller"]["params"]
    assert "controller.sources.dream" in stages["train-controller-dream"]["params"]
    assert "controller.sources.real" in stages["train-controller-real"]["params"]
    assert set(stages["train-controller"]["matrix"]["source"]) | {"real", "dream"} == set(
        PARAMS["controller"]["sources"]
    )
    for name, section in (("evaluate", "evaluate"), ("report", "report")):
        assert "--params params.yaml" in stages[name]["cmd"]
        assert section in stages[name]["params"] and "seeds" in stages[name]["params"]


def test_params_file_fills_every_option_not_given(cli, chain, tmp_path):
    """train-controller --params takes the source's settings from the file, and an option
    on the command line still wins."""
    params = yaml.safe_load((ROOT / "params-smoke.yaml").read_text())
    params["controller"]["sources"]["real"]["episodes"] = 7
    params["controller"]["hidden"] = 8
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))

    def train(name: str, *extra: str):
        r = cli(
            "train-controller",
            "--params",
            path,
            "--source",
            "real",
            *extra,
            "--images",
            chain["images"],
            "--vae",
            chain["vae"],
            "--plots",
            tmp_path,
            "--out",
            tmp_path / f"{name}.h5",
            "--metrics",
            tmp_path / f"{name}.json",
        )
        assert r.exit_code == 0, r.output
        return artefacts.read(tmp_path / f"{name}.h5", "controller").params

    got = train("a", "--seed", "3")
    assert got["episodes"] == 7 and got["hidden"] == 8
    assert got["epsilon_decay"] == params["controller"]["sources"]["real"]["epsilon_decay"]
    got = train("b", "--episodes", "5")  # an option on the command line wins
    assert got["episodes"] == 5 and got["hidden"] == 8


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
                module = ROOT / name.replace(".", "/")
                for file in (module.with_suffix(".py"), module / "__init__.py"):  # or a package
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
NO_OUTPUT_EFFECT |= {ROOT / "stages" / "__init__.py"}  # empty: `from stages import x`


def test_every_stage_lists_the_code_it_runs_as_deps():
    stages = _stages()
    problems = []
    for name, stage in stages.items():
        body = stage.get("do", stage)
        command = body["cmd"].split()[1].replace("-", "_")
        code = _closure(ROOT / "stages" / f"{command}.py") - NO_OUTPUT_EFFECT
        deps = {ROOT / d for d in body["deps"] if d.startswith(("wmhri/", "stages/"))}
        missing = sorted(str(p.relative_to(ROOT)) for p in code - deps)
        extra = sorted(str(p.relative_to(ROOT)) for p in deps - code)
        if missing or extra:
            problems.append(f"{name}: missing {missing}, not imported {extra}")
    assert not problems, f"dvc.yaml deps are not exactly the code each stage imports: {problems}"


def test_a_stage_that_loads_no_model_does_not_depend_on_the_model_code():
    """Editing M's code (wmhri/model.py) reruns train-mdn and what follows it (evaluate
    included: it plans in M when asked), never the image bank, V or the collected
    transitions."""
    stages = _stages()
    for name in ("generate-images", "generate-test-images", "train-vae", "collect"):
        assert "wmhri/model.py" not in stages[name]["deps"], name
    for name in ("train-mdn", "train-controller-dream", "dream", "evaluate"):
        assert "wmhri/model.py" in stages[name]["deps"], name


def test_every_stage_command_is_thin():
    """A stage reads its inputs, calls the library, writes its outputs: the body of each
    `command` (below its options and docstring) stays within 40 lines."""
    import ast

    for path in sorted((ROOT / "stages").glob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef) and node.name == "command":
                body = node.body[1:] if isinstance(node.body[0], ast.Expr) else node.body
                lines = body[-1].end_lineno - body[0].lineno + 1
                assert lines <= 40, f"{path}: command body is {lines} lines"


def test_the_optimism_rules_in_the_schema_are_the_imaginations():
    from wmhri.known import OPTIMISM_WHERE
    from wmhri.params import SCHEMA

    assert SCHEMA["controller"]["sources"]["mixed"]["optimism_where"][1] == OPTIMISM_WHERE


def test_the_explore_kinds_in_the_schema_are_the_learners():
    """params.py keeps torch out, so it writes the kinds again: every source with real
    steps must accept exactly what `wmhri.dyna` runs."""
    from wmhri.dyna import EXPLORE
    from wmhri.params import SCHEMA

    sources = SCHEMA["controller"]["sources"]
    for source in ("real", "mixed", "baseline"):
        assert sources[source]["explore"][1] == EXPLORE, source
    assert "explore" not in sources["dream"]
