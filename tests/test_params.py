"""params.yaml is the single source of values: every CLI default must agree with it."""

from pathlib import Path

import pytest
import yaml
from typer.main import get_command

from wmhri.cli import app

ROOT = Path(__file__).resolve().parents[1]
PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())
SECTIONS = {
    "generate-images": "images",
    "train-vae": "vae",
    "collect": "collect",
    "train-mdn": "mdn",
}


def _defaults(command: str) -> dict:
    cmd = get_command(app).commands[command]
    return {p.name: p.default for p in cmd.params}


@pytest.mark.parametrize("command, section", SECTIONS.items())
def test_cli_defaults_equal_params_yaml(command, section):
    defaults = _defaults(command)
    for key, value in PARAMS[section].items():
        assert key in defaults, f"params.yaml {section}.{key} is no option of {command}"
        assert defaults[key] == value, f"{command} --{key}: {defaults[key]} != {value}"
    assert defaults["seed"] == PARAMS["seed"]


def test_dvc_yaml_passes_every_param():
    dvc = (ROOT / "dvc.yaml").read_text()
    for section, values in PARAMS.items():
        if isinstance(values, dict):
            for key in values:
                assert f"${{{section}.{key}}}" in dvc, f"{section}.{key} not passed in dvc.yaml"
