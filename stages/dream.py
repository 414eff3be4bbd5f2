"""`wmhri dream`: imaginary rollouts seeded by a real image, decoded by V (the paper's Fig. 2)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import cv2
import numpy as np
import torch
import typer

from stages._mdn import load_mdn_for
from stages._options import DeviceOption
from stages._shared import load_controller_for, load_vae_and_bank
from wmhri import artefacts
from wmhri.console import err
from wmhri.imagination import rollout
from wmhri.params import check_options
from wmhri.plots import grid, save_png
from wmhri.rnn import RECURRENT, WithState
from wmhri.runtime import device_of, resolve_device, seed_everything
from wmhri.task import N_ACTIONS
from wmhri.tasks import get_task
from wmhri.vision import decode, encode

SHORT = {"object1": "obj1", "object2": "obj2", "object3": "obj3", "handover": "hand"}


def command(
    rollouts: Annotated[int, typer.Option(help="Imagined rollouts, one row each.")] = 6,
    steps: Annotated[int, typer.Option(help="Imagined steps per rollout.")] = 8,
    temperature: Annotated[float, typer.Option(help="M's sampling temperature.")] = 1.0,
    random_actions: Annotated[
        bool, typer.Option("--random-actions", help="Act at random instead of with the controller.")
    ] = False,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    controller: Annotated[Path, typer.Option(help="Controller that picks the actions.")] = Path(
        "data/controllers/dream-0.h5"
    ),
    mdn: Annotated[Path, typer.Option(help="Trained M.")] = Path("data/mdn.h5"),
    vae: Annotated[Path, typer.Option(help="Trained V.")] = Path("data/vae.h5"),
    images: Annotated[Path, typer.Option(help="Image bank (seed images).")] = Path(
        "data/images.h5"
    ),
    out: Annotated[Path, typer.Option(help="Output dreams.")] = Path("data/dreams.h5"),
    plot: Annotated[Path, typer.Option(help="Dreams PNG.")] = Path("data/plots/dreams.png"),
    device: DeviceOption = "auto",
) -> None:
    """Roll M forward from real images and decode every imagined latent with V."""
    check_options("dream", rollouts=rollouts, steps=steps, temperature=temperature)
    check_options("", seed=seed)
    dev = resolve_device(device)
    artefacts.prepare_outputs(out, plot)
    v, bank = load_vae_and_bank(vae, images, device=dev)
    model, _ = load_mdn_for(mdn, vae, v)
    if isinstance(model, RECURRENT):  # C reads [z, h]; V decodes z
        model = WithState(model)
    inputs = {"images": images, "vae": vae, "mdn": mdn}
    policy = None
    if not random_actions:
        policy, _ = load_controller_for(controller, vae, v)
        inputs["controller"] = controller
    gen, rng = seed_everything(seed), np.random.default_rng(seed)
    seeds, x0 = _starts(bank, v, model, rollouts, rng)
    latents, actions, rewards, dones = _roll(model, policy, x0, steps, temperature, gen, rng)
    latents = latents[..., : v.cfg.latent]  # without h, for a recurrent M
    decoded = decode(v, latents)
    data = dict(seed_images=seeds, latents=latents, actions=actions, rewards=rewards)
    data |= dict(dones=dones, images=decoded)
    params = dict(rollouts=rollouts, steps=steps, temperature=temperature)
    params |= dict(random_actions=random_actions, seed=seed)
    inputs = artefacts.provenance(inputs)
    artefacts.write(out, "dreams", data, params=params, inputs=inputs, attrs={"task": bank.task})
    short = [SHORT.get(a, a) for a in get_task(bank.task).action_names]
    save_png(plot, _sheet(seeds, decoded, actions, rewards, dones, short))
    err.print(
        f"wrote {out} and {plot}: {rollouts} rollouts, mean imagined return "
        f"{float(rewards.sum(1).mean()):.2f}"
    )


def _starts(bank, v, model, rollouts: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """Real seed images of the views the task starts in, and the inputs M steps from them
    (the latents; with h = 0 beside them for a recurrent M)."""
    task = get_task(bank.task)
    pool = np.flatnonzero(np.isin(bank.states, [task.view_of[s] for s in task.initial]))
    seeds = bank.images[rng.choice(pool, rollouts)]
    z0 = encode(v, seeds)[0]
    return seeds, model.start(z0) if isinstance(model, WithState) else z0


@torch.inference_mode()
def _roll(model, policy, z0: np.ndarray, steps: int, temperature: float, gen, rng):
    """Latents (R, steps+1, D) from the seed on; the action, reward and done taken at each."""
    r = len(z0)
    latents = [torch.from_numpy(z0)]
    actions = np.full((r, steps + 1), -1, np.int64)
    rewards = np.zeros((r, steps + 1), np.float32)
    dones = np.zeros((r, steps + 1), bool)
    alive = np.ones(r, bool)

    def choose(z: torch.Tensor) -> torch.Tensor:
        if policy is not None:
            return policy(z.to(device_of(policy))).argmax(-1).cpu()
        return torch.from_numpy(rng.integers(0, N_ACTIONS, r))

    def on_step(z: torch.Tensor, a: torch.Tensor, out) -> None:
        t = len(latents) - 1
        actions[alive, t] = a.numpy()[alive]
        rewards[alive, t] = out.reward.numpy()[alive]
        dones[:, t] = ~alive | out.done.numpy()
        alive[:] = alive & ~out.done.numpy()
        latents.append(out.z)

    rollout(model, latents[0], choose, temperature, gen, on_step, steps=steps)
    dones[:, steps] = True
    return torch.stack(latents, 1).numpy(), actions, rewards, dones


def _sheet(seeds, decoded, actions, rewards, dones, short) -> np.ndarray:
    """One rollout a row: the real seed (marked REAL in green), then imagined frames."""
    rows, labels = [], []
    for i in range(len(seeds)):
        seed_img = seeds[i].copy()
        cv2.rectangle(
            seed_img, (0, 0), (seed_img.shape[1] - 1, seed_img.shape[0] - 1), (0, 200, 0), 2
        )
        cv2.putText(seed_img, "REAL", (2, 10), cv2.FONT_HERSHEY_PLAIN, 0.7, (0, 160, 0), 1)
        frames = [seed_img]
        end = int(np.argmax(dones[i]))  # the step whose action ended the rollout
        for t in range(1, decoded.shape[1]):
            frames.append(decoded[i, t] if t <= end else np.full_like(seed_img, 255))
        taken = [f"{short[a]}({rewards[i, t]:+.0f})" for t, a in enumerate(actions[i]) if a >= 0]
        rows.append(np.stack(frames))
        labels.append(" ".join(taken[:4]) + (" ..." if len(taken) > 4 else ""))
    return grid(rows, labels, scale=2, label_width=230)
