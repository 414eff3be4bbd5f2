"""C: a Q-network on the latent, trained by DQN (replay buffer, target network, Huber loss)."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from wmhri import checkpoints
from wmhri.optim import Adam
from wmhri.rollout import oracle_chooser, random_chooser
from wmhri.runtime import device_of
from wmhri.task import N_ACTIONS


@dataclass(frozen=True)
class ControllerConfig:
    """The Q-network and its DQN training."""

    obs_dim: int = 4  # input size: V's latent (or 12 for one-hot states)
    hidden: int = 64  # hidden units of the Q-network's two layers
    gamma: float = 0.9  # discount
    lr: float = 3e-3  # Adam learning rate
    batch_size: int = 256  # minibatch of each update
    buffer_size: int = 50_000  # replay capacity, in transitions
    learning_starts: int = 64  # transitions stored before the first update
    replay_ratio: float = 1.0  # gradient updates per stored transition
    target_every: int = 100  # gradient updates between target-network syncs
    double: bool = True  # Double DQN: the online net picks the next action, the target rates it
    max_grad_norm: float = 10.0  # gradient-norm clipping
    epsilon_start: float = 1.0  # exploration at the first episode
    epsilon_end: float = 0.0  # exploration after the decay
    epsilon_decay: int = 200  # episodes over which epsilon decays linearly
    # V's own posterior noise on the real inputs a minibatch reads: each draws
    # x = mu + input_noise * sigma * N(0, 1), sigma V's for that image (0: mu alone)
    input_noise: float = 0.0


class Transitions(NamedTuple):
    """A typed minibatch of transitions."""

    obs: torch.Tensor  # (B, obs_dim)
    action: torch.Tensor  # (B,) int64
    reward: torch.Tensor  # (B,)
    next_obs: torch.Tensor  # (B, obs_dim)
    done: torch.Tensor  # (B,) float: 1 where the episode terminated (not truncated)


class ReplayBuffer:
    """A ring buffer over preallocated arrays. Each input may keep V's posterior standard
    deviation (`obs_sd`, 0 where none was given), for `sample`'s noise."""

    def __init__(self, capacity: int, obs_dim: int) -> None:
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.obs_sd = np.zeros((capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.action = np.zeros(capacity, np.int64)
        self.reward = np.zeros(capacity, np.float32)
        self.done = np.zeros(capacity, np.float32)
        self.capacity, self.size, self._next = capacity, 0, 0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        done: np.ndarray,
        obs_sd: np.ndarray | None = None,
    ) -> None:
        """Store a batch of transitions (leading axis B; a single one is B = 1), with V's
        posterior standard deviation of each input if given."""
        obs = np.atleast_2d(obs)
        idx = (self._next + np.arange(len(obs))) % self.capacity
        self.obs[idx], self.next_obs[idx] = obs, np.atleast_2d(next_obs)
        self.obs_sd[idx] = 0.0 if obs_sd is None else np.atleast_2d(obs_sd)
        self.action[idx], self.reward[idx], self.done[idx] = action, reward, done
        self._next = int((self._next + len(obs)) % self.capacity)
        self.size = min(self.capacity, self.size + len(obs))

    def sample(self, n: int, rng: np.random.Generator, noise: float = 0.0) -> Transitions:
        """n transitions drawn with replacement; with `noise`, each input is drawn from V's
        posterior around it, mu + noise * sd * N(0, 1) (next inputs stay V's means)."""
        idx = rng.integers(0, self.size, n)
        obs = self.obs[idx]
        if noise > 0:
            draw = rng.standard_normal(obs.shape).astype(np.float32)
            obs = obs + np.float32(noise) * self.obs_sd[idx] * draw
        return Transitions(
            torch.from_numpy(obs),
            *(
                torch.from_numpy(a[idx])
                for a in (self.action, self.reward, self.next_obs, self.done)
            ),
        )


class QNet(nn.Module):
    def __init__(self, cfg: ControllerConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.net = nn.Sequential(
            nn.Linear(cfg.obs_dim, cfg.hidden),
            nn.ReLU(),
            nn.Linear(cfg.hidden, cfg.hidden),
            nn.ReLU(),
            nn.Linear(cfg.hidden, N_ACTIONS),
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)  # (B, A)


def greedy_policy(q: QNet):
    """latent (D,) -> the action with the highest Q, for evaluation."""

    device = device_of(q)

    @torch.inference_mode()
    def act(x: np.ndarray) -> int:
        return int(q(torch.from_numpy(np.asarray(x, np.float32)[None]).to(device)).argmax())

    return act


class DQN:
    """Q-learning with a target network; acting, learning and the epsilon schedule."""

    def __init__(
        self,
        cfg: ControllerConfig,
        rng: np.random.Generator,
        q: QNet | None = None,
        device: torch.device | str = "cpu",
    ) -> None:
        self.cfg, self.rng = cfg, rng
        self.q = (q or QNet(cfg)).to(device)
        self.device = device_of(self.q)
        self.target = copy.deepcopy(self.q)
        self.opt = Adam(self.q.parameters(), lr=cfg.lr)  # multi-tensor: updates are tiny
        self._params = list(self.q.parameters())
        self.buffer = ReplayBuffer(cfg.buffer_size, cfg.obs_dim)
        self.updates = 0
        self._owed = 0.0  # fractional updates carried between calls

    def epsilon(self, episode: int) -> float:
        c = self.cfg
        frac = 1.0 if c.epsilon_decay == 0 else min(1.0, episode / c.epsilon_decay)
        return c.epsilon_start + frac * (c.epsilon_end - c.epsilon_start)

    @torch.inference_mode()
    def greedy(self, obs: np.ndarray) -> np.ndarray:
        """Greedy actions for observations (B, obs_dim)."""
        x = torch.from_numpy(np.atleast_2d(obs).astype(np.float32)).to(self.device)
        return self.q(x).argmax(-1).cpu().numpy()

    def act(self, obs: np.ndarray, epsilon: float) -> np.ndarray:
        """Epsilon-greedy actions (B,)."""
        actions = self.greedy(obs)
        explore = self.rng.random(len(actions)) < epsilon
        actions[explore] = self.rng.integers(0, N_ACTIONS, int(explore.sum()))
        return actions

    def observe(self, obs, action, reward, next_obs, done, obs_sd=None) -> None:
        """Store transitions (with V's posterior sd of each input, for `input_noise`), then
        take the updates the replay ratio owes."""
        self.buffer.add(obs, action, reward, next_obs, done, obs_sd)
        if len(self.buffer) < self.cfg.learning_starts:
            return
        self._owed += self.cfg.replay_ratio * len(np.atleast_1d(action))
        while self._owed >= 1:
            self._owed -= 1
            self.update(self.sample())

    def sample(self, n: int | None = None) -> Transitions:
        """A minibatch from the replay (`batch_size` by default), its inputs drawn with
        `input_noise`."""
        return self.buffer.sample(n or self.cfg.batch_size, self.rng, self.cfg.input_noise)

    def update(self, batch: Transitions) -> float:
        """One gradient step of the Huber TD loss (the batch may live on the CPU)."""
        batch = Transitions(*(t.to(self.device) for t in batch))
        n = len(batch.obs)
        # One forward of the online net over obs and next_obs: the next half only picks
        # the Double-DQN action, so it is detached.
        q_both = self.q(torch.cat([batch.obs, batch.next_obs]))  # (2B, A)
        with torch.no_grad():
            next_q = self.target(batch.next_obs)
            online = q_both[n:] if self.cfg.double else None
            target = td_target(batch.reward, batch.done, next_q, online, self.cfg.gamma)
        q = q_both[:n].gather(1, batch.action.unsqueeze(1)).squeeze(1)
        loss = F.smooth_l1_loss(q, target)
        self.opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(self._params, self.cfg.max_grad_norm, foreach=True)
        self.opt.step()
        self.updates += 1
        if self.updates % self.cfg.target_every == 0:
            self.target.load_state_dict(self.q.state_dict())
        return float(loss.detach())


def td_target(
    reward: torch.Tensor,
    done: torch.Tensor,
    next_q: torch.Tensor,
    next_q_online: torch.Tensor | None,
    gamma: float,
) -> torch.Tensor:
    """r + gamma (1 - done) Q_target(s', a*) (B,): a* the online net's greedy action
    (Double DQN) given its Q-values `next_q_online` (B, A), else the target net's own."""
    if next_q_online is not None:
        best = next_q.gather(1, next_q_online.argmax(-1, keepdim=True)).squeeze(1)
    else:
        best = next_q.max(-1).values
    return reward + gamma * (1 - done) * best


def load_controller(path):
    """C's Q-network from a `controller` artefact, and the artefact (its data and attributes)."""
    return checkpoints.load(path, "controller", ControllerConfig, QNet)


def behaviour(
    policy: str,
    rng: np.random.Generator,
    epsilon: float,
    obs_dim: int,
    device,
    optimal=None,
    epsilon_floor: float = 0.0,
):
    """`collect`'s behaviour policy, as (choose, on_step) for `rollout.run_episodes`:
    `epsilon-greedy` is a DQN learning as it acts (label-free; its exploration decays to
    `epsilon_floor`), `random` acts uniformly, `oracle-epsilon` acts optimally from the true
    state (`optimal`: the task's optimal action, pickplace's by default) with `epsilon`
    random actions."""
    if policy == "random":
        return random_chooser(rng), None
    if policy == "oracle-epsilon":
        return oracle_chooser(rng, epsilon, *([optimal] if optimal else [])), None
    agent = DQN(ControllerConfig(obs_dim=obs_dim, epsilon_end=epsilon_floor), rng, device=device)

    def choose(x: np.ndarray, state: int, episode: int) -> int:
        return int(agent.act(x, agent.epsilon(episode))[0])

    def on_step(x, logvar, a, r, x2, terminated) -> None:
        agent.observe(x, a, r, x2, terminated)

    return choose, on_step
