"""What M would teach a dream-trained C: the greedy policy of the MDP M implies over the
task's states, and that policy's exact success in the real task (a diagnostic: the
states only score M, no learner reads them).

`reward_any_action` asks whether M's reward head is right about each (state, action)
pair; a wrong pair need not matter (M may say "0" where the truth is "-5", and still rank
the right action first) and a right pair can still mislead through M's transitions. This
asks the question a dream-trained C answers: step M from real latents of each state with
each action, map its next latents to V's nearest state centroid, solve the small MDP that
results (rewards, ends and next states as M samples them), and run its greedy policy in
the true task. A state where that policy is wrong is one a C trained only in M is taught
to get wrong.
"""

from __future__ import annotations

import numpy as np
import torch

from wmhri.floor import policy_success
from wmhri.tasks import Task
from wmhri.vision import nearest

SAMPLES = 500  # M's draws of each (state, action) pair


@torch.no_grad()
def model_policy(
    model,
    mu: np.ndarray,
    state: np.ndarray,
    centroids: np.ndarray,
    task: Task,
    gen: torch.Generator,
    gamma: float = 0.9,
    samples: int = SAMPLES,
    h: torch.Tensor | None = None,
) -> dict | None:
    """M's own greedy policy and its success in the real task (None where a frame does
    not show the state, `task.observable` false: there the states are not M's inputs).

    mu (N, D): recorded latents, state (N,): their true states, centroids (V, D): V's
    centroid of each view; for a recurrent M, h (N, H): its state before each of those
    steps, from its own run over the recorded episode so far. Returns `success` (the
    exact success probability of M's greedy policy from the task's start states, a state
    M was never shown counting as a failure); `margins`, per state, M's value of the right
    action minus that of the best wrong one (below 0 where M prefers a wrong one), and the
    smallest, `margin`, with its state and that wrong action; `wrong`, each state where
    M's greedy action is not the optimal one; `unseen` states; `gamma` and `samples`.
    """
    if not task.observable:
        return None
    reward, live = _model_mdp(model, mu, state, centroids, task, gen, samples, h)
    seen = np.isin(np.arange(task.n_states), state)
    q = _q_values(reward, live, seen, gamma, task.max_steps)
    policy = np.where(seen, q.argmax(1), -1)
    names, acts = task.state_names, task.action_names
    margins, wrong = {}, {}
    for s in np.flatnonzero(seen):
        right = task.optimal_action(int(s))
        margins[names[s]] = float(q[s, right] - np.delete(q[s], right).max())
        if policy[s] != right:
            wrong[names[s]] = {"m_action": acts[policy[s]], "right_action": acts[right]}
    least = min(margins, key=margins.get) if margins else None
    rival = None if least is None else _rival(q, names.index(least), task)
    return {
        "success": policy_success(task, policy),
        "margin": margins[least] if least else float("nan"),
        "margin_state": least,
        "margin_action": rival,
        "margins": margins,
        "wrong": wrong,
        "unseen": [names[s] for s in np.flatnonzero(~seen)],
        "gamma": gamma,
        "samples": samples,
    }


def _rival(q: np.ndarray, s: int, task: Task) -> str:
    """The wrong action M values most in state s."""
    others = q[s].copy()
    others[task.optimal_action(s)] = -np.inf
    return task.action_names[int(others.argmax())]


def _model_mdp(model, mu, state, centroids, task: Task, gen, samples: int, h=None):
    """M's expected reward (S, A) and its probability of each next state without an end
    (S, A, S), from `samples` steps of each pair drawn from the state's real latents (and
    a recurrent M's h at them)."""
    n, n_act = task.n_states, len(task.action_names)
    to_state = np.full(len(centroids), -1)  # view -> state: one each where observable
    to_state[list(task.view_of)] = np.arange(n)
    reward, live = np.zeros((n, n_act)), np.zeros((n, n_act, n))
    for s in np.unique(state):
        rows = torch.from_numpy(np.flatnonzero(state == s))
        rows = rows[torch.randint(len(rows), (samples,), generator=gen)]
        z = torch.from_numpy(mu)[rows]  # (samples, D)
        for a in range(n_act):
            act = torch.full((samples,), a)
            if h is None:
                out = model.step(z, act, 1.0, gen)
            else:
                out = model.step(z, act, h[rows.to(h.device)], 1.0, gen)
            reward[s, a] = float(out.reward.float().mean())
            going = ~out.done.cpu().numpy()
            nxt = to_state[nearest(out.z.cpu().numpy()[going], centroids)]
            live[s, a] = np.bincount(nxt, minlength=n) / samples
    return reward, live


def _q_values(reward, live, seen, gamma: float, steps: int) -> np.ndarray:
    """Q (S, A) of the MDP by `steps` rounds of value iteration; a state M was never
    shown is worth 0 (M says nothing about it)."""
    value = np.zeros(len(reward))
    for _ in range(steps):
        q = reward + gamma * live @ value  # (S, A)
        value = np.where(seen, q.max(1), 0.0)
    return q
