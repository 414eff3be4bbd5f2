"""Success per shown order on the sequence task: does a C that scores about 83% fail one
of the six orders every time (5/6 = 83.3%), or all of them now and then? The true state is
read only to score (which order the human showed); C acts from [z, h] as in evaluate.

    .venv/bin/python scripts/sequence_orders.py DIR C.h5 [C.h5 ...]

DIR holds vae.h5, test-images.h5 and the rnn M m4.h5 (scripts/sequence_iterate.sh's
names); 600 episodes per controller, evaluation seed 5000.
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from stages._mdn import load_mdn_for, memory_model_for
from stages._shared import load_controller_for, load_vae_and_bank
from wmhri.env import HRIEnv
from wmhri.errors import WmhriError
from wmhri.rollout import Observer, RecurrentObserver, run_episodes
from wmhri.tasks.sequence import STATES, _key


def recurrent_controller(d: Path, controller: Path, v, mdn: Path | None = None, vae=None):
    """C and the rnn M whose h it reads, with evaluate's checks (C reads [z, h] of an rnn M,
    and that M is the one it was trained with); a one-line exit otherwise. M and V are
    DIR's m4.h5 and vae.h5 unless `mdn` and `vae` name them."""
    mdn, vae = mdn or d / "m4.h5", vae or d / "vae.h5"
    q, art = load_controller_for(controller, vae, v)
    try:
        model = memory_model_for(art, controller, mdn, vae, v, {})
    except WmhriError as exc:
        raise SystemExit(f"error: {exc}") from None
    if model is None:
        raise SystemExit(f"{controller}: reads z alone; this script scores C's on [z, h]")
    return q, model


def recurrent_run(d: Path, controller: Path | None):
    """What a test-bank run of a C on [z, h] needs: the env, the observer (V and M's h),
    C's Q-network and the rnn M (without a controller: no Q-network, M alone, enough to
    play by the true state)."""
    v, bank = load_vae_and_bank(d / "vae.h5", d / "test-images.h5", test_bank_ok=True)
    if controller is None:
        q, model = None, load_mdn_for(d / "m4.h5", d / "vae.h5", v)[0]
        if not hasattr(model, "advance"):
            raise SystemExit(f"error: {d / 'm4.h5'} is an mlp M; this script reads an rnn M's h")
    else:
        q, model = recurrent_controller(d, controller, v)
    observer = RecurrentObserver(Observer(v, bank.images), model)
    return HRIEnv(task="sequence", image_bank=bank), observer, q, model


def per_order(d: Path, controller: Path, episodes: int = 600) -> dict[str, float]:
    env, observer, q, _ = recurrent_run(d, controller)
    orders: list[str] = []

    def choose(x: np.ndarray, state: int, ep: int) -> int:
        if len(orders) == ep:  # the episode's first step: the order it shows
            orders.append(_key(STATES[state][1]))
        with torch.no_grad():
            return int(q(torch.from_numpy(x[None]).float()).argmax(1)[0])

    rec = run_episodes(env, observer, choose, episodes, 5000)
    won = Counter(o for o, s in zip(orders, rec.successes, strict=True) if s)
    shown = Counter(orders)
    return {o: won[o] / shown[o] for o in sorted(shown)}


if __name__ == "__main__":
    folder = Path(sys.argv[1])
    for c in sys.argv[2:]:
        rates = per_order(folder, Path(c))
        print(Path(c).name, " ".join(f"{o}: {100 * r:.0f}%" for o, r in rates.items()))
