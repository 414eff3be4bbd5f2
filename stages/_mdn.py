"""Loading M, or the transitions M learns from, for a V: checks the M stages share."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stages._shared import made_for
from wmhri import artefacts, checkpoints
from wmhri.errors import UsageError, WmhriError
from wmhri.model import load_mdn
from wmhri.rnn import RECURRENT, inputs_along
from wmhri.vision import VAE


def load_mdn_for(mdn: Path, vae: Path, v: VAE):
    """M and its artefact, refusing an M whose latent or provenance disagrees with V."""
    model, art = load_mdn(mdn)
    d = model.cfg.latent
    hint = "retrain M on transitions encoded by this V"
    made_for(v, vae, mdn, (model, art), d, f"M works on {d}-dimensional latents", hint)
    checkpoints.check_made_from(art, "vae", vae, "retrain M (collect, train-mdn) with this V")
    return model, art


def load_transitions_for(transitions: Path, vae: Path, v: VAE) -> artefacts.Artefact:
    """Recorded transitions M can learn from: encoded by this V, with a next state to learn
    and at least two episodes (one to train on, one held out)."""
    tr = artefacts.read(transitions, "transitions")
    latent = tr["mu"].shape[1]
    if latent != v.cfg.latent:
        raise WmhriError(
            f"{transitions}: latents have {latent} dimensions but {vae} has "
            f"{v.cfg.latent}; recollect with this V"
        )
    checkpoints.check_made_from(tr, "vae", vae, "rerun collect with this V")
    if tr["terminated"].all():
        raise WmhriError(
            f"{transitions}: no non-terminal transitions to learn the next state "
            "from; collect more --episodes (or with another --policy)"
        )
    episodes = len(np.unique(tr["episode"]))
    if episodes < 2:
        raise WmhriError(
            f"{transitions}: has {episodes} episode(s); M needs at least 2 "
            "(one to train on, one held out): collect more --episodes"
        )
    return tr


def memory_model_for(art, controller: Path, mdn: Path, vae: Path, v: VAE, cache: dict):
    """The recurrent M whose h a C with memory reads (None for a C without), loaded once
    into `cache`; refused unless it is an rnn M of h's size that C was trained with."""
    memory = art.attrs.get("memory", 0)
    if not memory:
        return None
    if mdn not in cache:
        cache[mdn] = load_mdn_for(mdn, vae, v)[0]
    model = cache[mdn]
    if not hasattr(model, "advance"):
        raise WmhriError(
            f"{controller}: reads [z, h] of a recurrent M but {mdn} is an mlp M; give "
            "--mdn the rnn M it was trained with"
        )
    hint = "give --mdn the rnn M the controller was trained with"
    checkpoints.check_made_from(art, "mdn", mdn, hint)
    if model.memory != memory:
        raise WmhriError(f"{mdn}: h has {model.memory} dimensions, C reads {memory}; {hint}")
    return model


def recorded_transitions(art, mdn: Path) -> Path:
    """Optimism in --mdn's M and no --transitions: the file M records it learnt from."""
    recorded = [i["path"] for i in art.inputs if i.get("role") == "transitions"]
    if not recorded or not Path(recorded[0]).exists():
        where = f" ({recorded[0]} is gone)" if recorded else ""
        raise UsageError(
            f"--optimism in --mdn's M needs --transitions, the real transitions "
            f"{mdn} learnt from{where}; give it (or set --optimism 0)"
        )
    return Path(recorded[0])


def known_pairs(transitions: Path, art, mdn: Path, model, vae: Path, v):
    """Optimism in --mdn's M (dream; mixed with an rnn M): C's inputs at the real steps M
    learnt from ([z, h] with an rnn M, h from M run over each episode) and the actions
    taken there: R-MAX's known pairs with m = 1 (one step within the radius makes a pair
    tried, from M's training or held-out episodes alike)."""
    artefacts.read(transitions, "transitions")  # a missing or wrong file: its own error
    hint = "give the transitions M learnt from"
    checkpoints.check_made_from(art, "transitions", transitions, hint)
    tr = load_transitions_for(transitions, vae, v)
    x = inputs_along(model, tr.data) if isinstance(model, RECURRENT) else tr["mu"]
    return x.astype(np.float32), tr["action"].astype(np.int64)
