"""The sources C can learn from, and the settings that differ by source (pure data)."""

from __future__ import annotations

from dataclasses import dataclass

SOURCES = ("real", "dream", "mixed", "baseline")
# How mixed and the baseline explore by default (`wmhri.dyna.EXPLORE`; real's entry below
# says `unsolved`): `avoid`, among the actions no real step of C's near this input took,
# greedy where all were, and no greedy retake of an action that failed near the input
# while another has not (README, "Avoiding a failure seen"); a dream's exploration is free
# and stays uniform.
EXPLORE_DEFAULT = "avoid"
# The scale of V's posterior noise on the real inputs C learns from (`ControllerConfig.
# input_noise`; 0: V's mean latent alone) for the sources with real steps; a dream's inputs
# are M's draws, with no V posterior to draw from.
INPUT_NOISE_DEFAULT = 0.0
READS_M = ("real", "mixed")  # with the rnn arch these act reading --mdn's h (dream: its M)


@dataclass(frozen=True)
class SourceDefaults:
    """Defaults that differ by source: imagined exploration is free, real is not."""

    episodes: int  # training episodes (real ones for real and mixed, imagined for dream)
    epsilon_decay: int  # episodes over which epsilon decays from 1 to its floor
    replay_ratio: float  # gradient updates per stored transition
    epsilon_end: float  # exploration left after the decay
    explore: str = EXPLORE_DEFAULT  # how a real step explores (a dream's: uniform, free)
    # what only the sources that imagine use (dream and mixed set their own below)
    imagine_until: float = 1.0  # mixed: the fraction of episodes C imagines in (then real only)
    optimism: float = 0.0  # reward imagined for an action no real input nearby took (0: off)
    optimism_where: str = "pair"  # pair: any untried pair; state: only at known inputs


# Pessimism at known inputs, the imagining sources' default: an imagined action that no real
# step near a known input took pays -4.9 and ends the rollout (README, "Pessimism at known
# inputs by default"; chosen on photo tuning Ms, kept on two render draws).
PESSIMISM = {"optimism": -4.9, "optimism_where": "state"}

SOURCE_DEFAULTS = {
    # A real C explores only where no action has paid near the input yet (`unsolved`):
    # 58 episodes sooner to solve over two data draws, success held (README, "Exploring
    # only where nothing has paid"); mixed was later with it and keeps `avoid`.
    "real": SourceDefaults(
        episodes=1000, epsilon_decay=200, replay_ratio=1.0, epsilon_end=0.0, explore="unsolved"
    ),
    # In a dream exploring costs nothing, so it never stops: a greedy dreamer can lock onto
    # a wrong action whose untried alternative the network values below it.
    # One update per 4 imagined transitions: imagined data is free to regenerate, so fewer,
    # fresher updates suffice (100% on 4 seeds at 0.25, as at 0.5 and 1.0).
    # An imagined action no real step near a known input took is read as a failure
    # (pessimism at known inputs): M's guess at a pair its data never tried is not taught
    # (README, "Pessimism at known inputs by default"; it needs M's transitions).
    "dream": SourceDefaults(
        episodes=1000,
        epsilon_decay=300,
        replay_ratio=0.25,
        epsilon_end=0.05,
        explore="uniform",
        **PESSIMISM,
    ),
    # Mixed treats an imagined action no real step near a known input took as a failure: on
    # two data draws (README, "Pessimism at known inputs by default") that kept C's from
    # losing in the real-only tail what imagination had taught them (a seed at 57.4%
    # without it). Imagination stays on to the end: with `avoid` exploration it did as well
    # as stopping at 0.6 of the episodes on two data draws (README, "Imagination on to the
    # end, with avoid"), at about twice the time, and needs no stop chosen by hand.
    "mixed": SourceDefaults(
        episodes=150,
        epsilon_decay=30,
        replay_ratio=1.0,
        epsilon_end=0.0,
        imagine_until=1.0,
        **PESSIMISM,
    ),
    # Mixed's matched model-free baseline: its episodes and epsilon schedule, and as many
    # gradient updates per real step as mixed takes (1 real + 6 imagined), with no model.
    # The replay ratio was chosen by a sweep on the tuning seeds (README, Results).
    "baseline": SourceDefaults(episodes=150, epsilon_decay=30, replay_ratio=7.0, epsilon_end=0.0),
}
