# A tiny parameter set for a full real `dvc repro` in well under two minutes (CI uses it:
# tests/test_pipeline.py). Use it with `make smoke`, or copy it over params.yaml.
task: pickplace
seed: 0  # V, M, the training bank and collect; sweep it with `dvc exp run -S seed=1`
# The controllers are trained and evaluated once per seed here (DVC matrix). These seeds were
# never used to choose a hyperparameter: sweeps run on `tuning_seeds` (scripts/tune.py).
seeds: [10, 11]
tuning_seeds: [0, 1, 2]

images:  # generate-images
  style: render
  per_state: 8
  size: 64
  val_fraction: 0.25
  test_seed: 7919  # the test bank (data/test-images.h5): only evaluate reads it

vae:  # train-vae
  latent: 4
  beta: 1.0
  objective: reconstruct  # the paper's VAE; augment: encode jittered copies (wmhri/augment.py)
  interact: 0  # predictive only: real random-action episodes V learns rewards from
  head_batch: 128  # predictive only: transitions the heads learn from per minibatch of images
  balance: 0.0  # predictive only: reward classes weighted by frequency ** -balance
  epochs: 3
  batch_size: 32
  lr: 0.001
  min_probe: 0.99  # a 3-epoch V warns: the smoke checks the warning, not V
  rounds: 1  # predictive only: Vs in turn, each later one also learning from the DQN play its
  #   predecessor's latents taught (train-vae --rounds)
  round_episodes: 1000  # --rounds: real episodes each later round plays
  round_epsilon_floor: 0.3  # --rounds: the round's DQN keeps this exploration
  copies: 0  # jittered copies V also reads each image through, averaged (test-time augmentation)

collect:  # collect: label-free, the paper's recipe (transitions of a Q-learning run)
  episodes: 60
  policy: epsilon-greedy
  epsilon_floor: 0.0
  epsilon: 0.25  # oracle-epsilon only

mdn:  # train-mdn
  transitions: data/transitions.h5  # what M learns from: collect's, or iterate's last round
  components: 8
  hidden: 32
  epochs: 4
  batch_size: 64
  lr: 0.002
  val_fraction: 0.2
  fit_on: train  # train: M at its best held-out epoch; all: then refit on every episode
  balance: 0.0  # reward classes weighted by frequency ** -balance in M's loss (0: as observed)
  ensemble: 1  # members; > 1 trains an ensemble (on bootstrap resamples: resample)
  uncertainty: ensemble  # ensemble > 1: separate members, or dropout (E MC-dropout masks)
  dropout: 0.1  # uncertainty dropout: probability a hidden unit is dropped
  resample: bootstrap  # separate members: each on a bootstrap resample, or none (all the data)
  arch: mlp
  rnn_state: 32
  min_any_action: 0.9  # health check: warn below this reward accuracy over every action
  min_margin: 1.5  # health check: warn where M's own policy holds a state's right action
  #   less than this above a wrong one (gamma 0.9; train-mdn --min-margin)

iterate:  # iterate: World Models' iterative procedure, off by default (no rounds)
  # [4] adds the stage iterate@4: 4 rounds of train-mdn -> dream C -> recollect after collect;
  # point mdn.transitions at data/iterate/4/transitions.h5 so M learns from all of it
  rounds: []
  episodes: 2000  # recollect: new real episodes a round
  epsilon: 0.1  # recollect: random-action probability
  imagined_episodes: 5000  # each round's dream C
  epsilon_decay: 2500
  first_imagined_episodes: 10000  # round 1's dream C, whose M knows only collect's data
  first_epsilon_decay: 5000
  optimism: 0.0  # each round's dream C: an untried pair's reward (0: off; below 0: tried late)
controller:  # train-controller (C), shared by the sources
  hidden: 32
  gamma: 0.9
  lr: 0.003
  batch_size: 64
  target_every: 100
  temperature: 1.0
  parallel: 8
  imagined_per_real: 2
  model_epochs: 1
  model_refit_steps: 32  # M online: at most this many minibatches a refit (0: model_epochs)
  model_batch_size: 64  # M online (mixed, real --train-model): minibatch
  model_lr: 0.002  # M online: Adam learning rate
  model_ensemble: 1  # mixed: members of the online M (an ensemble on bootstrap resamples)
  model_uncertainty: ensemble  # mixed: members as bootstrap models, or dropout masks
  gate_quantile: 0.0  # mixed: imagine only within this quantile of M's disagreement (0: off)
  imagine_epsilon: 1.0  # mixed: epsilon of imagined actions (1: random)
  act_plan: 0  # mixed: plan each real action this deep in the online M (0: C's epsilon-greedy)
  act_plan_samples: 8  # mixed, act_plan > 0: next latents drawn from M per branch
  input_noise: 0.0  # real, mixed, baseline: C learns from mu + this x V's posterior sd x N(0, 1)
  #   per stored real input, drawn afresh each minibatch (0: V's mean latent alone)
  restarts: 1  # dream: C's trained (seeds seed, seed + 1, ...); the best inside M is kept
  imagined_reward: class  # dream, mixed: pay C M's likeliest reward class, or expected: its mean
  probe_every: 5
  sources:  # what differs by source; `needs` is the stage's extra dependency
    real:
      episodes: 30
      epsilon_decay: 20
      replay_ratio: 1.0
      epsilon_end: 0.0
      explore: unsolved  # a real step: uniform (epsilon-greedy), untried (among the
      #   actions no real step of C's near this input took), avoid (untried, and no
      #   greedy retake of an action that failed nearby), settle (avoid, and an action
      #   that paid nearby and never failed there is taken: no exploring) or unsolved
      #   (avoid, exploring only where no action paid nearby so; C acts greedily elsewhere)
      needs: stages/train_controller.py  # learns from the env alone (mdn.arch rnn: data/mdn.h5)
    dream:
      episodes: 40
      epsilon_decay: 20
      replay_ratio: 0.25
      epsilon_end: 0.05
      optimism: -4.9  # an imagined action no real step near a known input took: read as a
      #   failure (needs M's transitions: dvc.yaml passes mdn.transitions; 0: M's guess)
      optimism_where: state  # state: only where the imagined input is near a real one; pair: any
      needs: data/mdn.h5  # learns inside M alone
    mixed:
      episodes: 10
      epsilon_decay: 4
      replay_ratio: 1.0
      epsilon_end: 0.0
      imagine_until: 1.0  # after this fraction of the episodes, real steps only (1: never)
      optimism: -4.9  # an imagined action no real step near a known input took: read as a
      #   failure (0: M's guess; above 0: R-MAX optimism)
      optimism_where: state  # state: only where the imagined input is near a real one; pair: any
      explore: avoid  # how a real step explores (the kinds as real's entry lists them)
      needs: stages/train_controller.py  # learns its own M online (mdn.arch rnn: data/mdn.h5)
    baseline:  # mixed's matched model-free DQN: same episodes, schedule, updates per step
      episodes: 10
      epsilon_decay: 4
      replay_ratio: 3.0
      epsilon_end: 0.0
      explore: avoid  # how a real step explores (the kinds as real's entry lists them)
      needs: stages/train_controller.py

dream:  # dream (the Fig. 2 rollouts)
  rollouts: 2
  steps: 3
  temperature: 1.0

evaluate:  # evaluate (the paper's 10 x 100 protocol, on the test bank)
  runs: 2
  episodes: 10
  split: all
  seed: 5000  # tuning evaluated with seed 1000 on the training bank; reports use this one
  plan: 0  # expectimax depth in M per decision, C's values at the leaves (0: C alone)
  plan_samples: 8  # planning: next latents drawn from M per branch
  plan_reward: class  # planning: M's likeliest reward class, or expected (its mean under M)
  plan_temperature: 1.0  # planning: M's sampling temperature (near 0: each component's mean)
  plan_source: all  # planning: every controller plans, or only this source's (others: C alone)

report:  # the smoke's own targets: a tiny V cannot separate the states, so these check that
  # the protocol runs and reports every metric (a missing one fails), not how well C learns
  targets:
    - {source: real, metric: policy_accuracy, min: 0.2}
    - {source: dream, metric: policy_accuracy, min: 0.2}
    - {source: mixed, metric: success_mean, min: 0.0}
    - {source: baseline, metric: solved_fraction, min: 0.0}
    - {source: mixed, metric: episodes_to_solve_vs_baseline, max: 1.0}
