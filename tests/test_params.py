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
