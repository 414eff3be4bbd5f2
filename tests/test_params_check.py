from pathlib import Path

import pytest
import yaml

from wmhri.errors import UsageError, WmhriError
from wmhri.params import check_options, load_params

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", ["params.yaml", "params-smoke.yaml"])
def test_shipped_params_are_valid(name):
    assert load_params(ROOT / name)["mdn"]["components"] > 0


def _write(tmp_path, mutate):
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    mutate(params)
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    return path


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda p: p["mdn"].pop("components"), "key 'mdn.components' is missing"),
        (lambda p: p["vae"].update(epochs="ten"), "'vae.epochs' must be int"),
        (lambda p: p["mdn"].update(components=0), "'mdn.components' must be >= 1"),
        (lambda p: p["collect"].update(policy="greedy"), "'collect.policy' must be one of"),
        (
            lambda p: p["controller"]["sources"]["dream"].update(episodes=-1),
            "'controller.sources.dream.episodes' must be >= 1",
        ),
        (lambda p: p["images"].update(colour=3), "unknown key 'images.colour'"),
        (  # a key that moved says where to
            lambda p: p["controller"].update(explore="uniform"),
            "unknown key 'controller.explore'; each source with real steps now sets its own",
        ),
        (
            lambda p: p["controller"]["sources"]["dream"].update(explore="avoid"),
            "unknown key 'controller.sources.dream.explore'",
        ),
        (lambda p: p.update(seed=True), "'seed' must be int"),
    ],
)
def test_bad_params_name_the_key(tmp_path, mutate, message):
    with pytest.raises(WmhriError, match=message.replace("(", r"\(")):
        load_params(_write(tmp_path, mutate))


def test_not_yaml(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("mdn: [unclosed\n")
    with pytest.raises(WmhriError, match="not valid YAML"):
        load_params(path)


def test_cli_reports_one_line(cli, tmp_path):
    path = _write(tmp_path, lambda p: p["dream"].update(steps=0))
    r = cli("check-params", path)
    assert r.exit_code == 1
    assert r.stderr.strip() == f"error: {path}: 'dream.steps' must be >= 1, got 0"


@pytest.mark.parametrize(
    "command, section, key, bad",
    [
        ("generate-images", "images", "val_fraction", "0"),
        ("train-mdn", "mdn", "components", "0"),
        ("train-vae", "vae", "lr", "0"),
        ("collect", "collect", "epsilon", "1.5"),
        ("evaluate", "evaluate", "runs", "0"),
    ],
)
def test_cli_and_params_file_refuse_the_same_values(cli, tmp_path, command, section, key, bad):
    """One rule per parameter: a value the params file may not hold, the option refuses."""
    flag = "--" + key.replace("_", "-")
    r = cli(command, flag, bad, "--out", tmp_path / "never.h5")
    assert r.exit_code == 2 and f"error: {flag} must be" in r.stderr, r.output
    assert not (tmp_path / "never.h5").exists()
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params[section][key] = yaml.safe_load(bad)
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    with pytest.raises(WmhriError, match=f"'{section}.{key}' must be"):
        load_params(path)


@pytest.mark.parametrize("source", ["real", "mixed"])
def test_check_params_refuses_rnn_sources_not_depending_on_m(cli, tmp_path, source):
    """With the rnn arch the real and mixed controllers read M's h: a variant that forgets
    their `needs` would let DVC run them before (or without rerunning after) train-mdn."""

    def mutate(p):
        p["mdn"]["arch"] = "rnn"
        for s in ("real", "mixed"):
            p["controller"]["sources"][s]["needs"] = "data/mdn.h5"
        p["controller"]["sources"][source]["needs"] = "stages/train_controller.py"

    r = cli("check-params", _write(tmp_path, mutate))
    assert r.exit_code == 1
    assert f"the {source} source reads data/mdn.h5" in r.stderr
    assert f"set controller.sources.{source}.needs: data/mdn.h5" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_check_params_accepts_an_rnn_variant_with_its_needs(cli, tmp_path):
    def mutate(p):
        p["mdn"]["arch"] = "rnn"
        for s in ("real", "mixed"):
            p["controller"]["sources"][s]["needs"] = "data/mdn.h5"

    r = cli("check-params", _write(tmp_path, mutate))
    assert r.exit_code == 0, r.stderr


def test_check_params_refuses_a_mixed_source_that_would_never_imagine(cli, tmp_path):
    """params-smoke.yaml once had mixed at 8 episodes imagining until 0.6 of them (4.8,
    within the 5 warm-up episodes): check-params must catch it before any stage runs."""

    def mutate(p):
        p["controller"]["sources"]["mixed"].update(episodes=8, imagine_until=0.6)
        p["controller"]["sources"]["baseline"].update(episodes=8)  # still mixed's match

    path = _write(tmp_path, mutate)
    r = cli("check-params", path)
    assert r.exit_code == 1
    assert r.stderr.startswith(f"error: {path}: controller.sources.mixed: --source mixed")
    assert "would learn from real steps alone" in r.stderr


@pytest.mark.parametrize(
    "key, value, says",
    [
        ("episodes", 500, "controller.sources.baseline.episodes is 500 but mixed's is 150"),
        ("epsilon_decay", 60, "controller.sources.baseline.epsilon_decay is 60 but mixed's is 30"),
        ("epsilon_end", 0.05, "controller.sources.baseline.epsilon_end is 0.05 but mixed's is 0"),
        ("replay_ratio", 1.0, "controller.sources.baseline.replay_ratio is 1 but mixed makes 7"),
    ],
)
def test_check_params_refuses_a_baseline_not_matched_to_mixed(cli, tmp_path, key, value, says):
    """The report divides mixed's episodes to solve by the baseline's: a variant that
    changes one source's budget or schedule and not the other's would report a ratio of
    two different experiments."""
    path = _write(tmp_path, lambda p: p["controller"]["sources"]["baseline"].update({key: value}))
    r = cli("check-params", path)
    assert r.exit_code == 1
    assert r.stderr.startswith(f"error: {path}: {says}")
    assert len(r.stderr.strip().splitlines()) == 1


def test_a_variant_changing_both_budgets_passes_and_the_stage_refuses_one(cli, tmp_path):
    def both(p):
        for s in ("mixed", "baseline"):
            p["controller"]["sources"][s].update(episodes=500, epsilon_decay=250)

    assert cli("check-params", _write(tmp_path, both)).exit_code == 0
    path = _write(tmp_path, lambda p: p["controller"]["sources"]["mixed"].update(episodes=500))
    r = cli("train-controller", "--params", path, "--source", "baseline", "--seed", "0")
    assert r.exit_code != 0
    assert "controller.sources.baseline.episodes is 150 but mixed's is 500" in r.stderr
    assert not (tmp_path / "data").exists()


def test_each_imagining_source_takes_its_own_optimism_from_the_file():
    """Mixed's and dream's optimism are their own entries: one set for a mixed experiment
    must not move the dream stage (nor iterate's rounds, which pass theirs), and the
    sources that do not imagine get none."""
    from wmhri.learn import Settings, from_params

    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    sources = p["controller"]["sources"]
    assert sources["mixed"]["optimism"] == sources["dream"]["optimism"] == -4.9
    sources["mixed"]["optimism"] = 3.0
    assert from_params(p, "mixed")["optimism"] == 3.0
    assert from_params(p, "dream")["optimism"] == -4.9
    sources["dream"]["optimism"] = 0.0
    dream = Settings(source="dream", **from_params(p, "dream")).resolved()
    assert dream.optimism == 0.0 and dream.optimism_where == "state"
    for source in ("real", "baseline"):
        assert "optimism" not in from_params(p, source)
    mixed = Settings(source="mixed").resolved()  # no file: the source's defaults
    assert (mixed.imagine_until, mixed.optimism, mixed.optimism_where) == (1.0, -4.9, "state")
    assert Settings(source="real").resolved().optimism == 0.0


def test_restarts_need_the_pipeline_seeds_that_far_apart(cli, tmp_path):
    """With controller.restarts K, pipeline seed S's dream C is the best of S..S+K-1:
    seeds closer than K would share C's, and the report would count one C twice."""

    def restarts(k, seeds):
        return lambda p: (p["controller"].update(restarts=k), p.update(seeds=seeds))

    close = _write(tmp_path, restarts(2, [10, 11, 13]))
    for args in (("check-params", close),
                 ("train-controller", "--params", close, "--source", "dream")):  # fmt: skip
        r = cli(*args)
        assert r.exit_code == 1 and "Traceback" not in r.output
        assert "controller.restarts 2 trains dream seeds 10..11 for seed 10" in r.stderr
        assert "overlapping seed 11's" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "data").exists()
    assert cli("check-params", _write(tmp_path, restarts(2, [13, 10, 15]))).exit_code == 0


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_a_float_option_that_is_not_finite_is_refused(value):
    """NaN passes every comparison, so a range check alone would let it through."""
    with pytest.raises(UsageError, match="--plan-temperature must be a finite number"):
        check_options("evaluate", plan_temperature=value)
