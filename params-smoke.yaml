# A tiny parameter set for a full real `dvc repro` in well under two minutes (CI uses it:
# tests/test_pipeline.py). Use it with `make smoke`, or copy it over params.yaml.
seed: 0

images:
  per_state: 8
  size: 64
  val_fraction: 0.25

vae:
  latent: 4
  beta: 1.0
  epochs: 3
  batch_size: 32
  lr: 0.001

collect:
  episodes: 40
  policy: oracle-epsilon
  epsilon: 0.25

mdn:
  components: 8
  hidden: 32
  epochs: 4
  batch_size: 64
  lr: 0.002
  val_fraction: 0.2

controller:
  hidden: 32
  gamma: 0.9
  lr: 0.003
  batch_size: 64
  target_every: 100
  temperature: 1.0
  parallel: 8
  imagined_per_real: 2
  imagine_until: 0.6  # mixed: after this fraction of the episodes, real steps only
  model_epochs: 1
  sources:
    real:
      episodes: 30
      epsilon_decay: 20
      replay_ratio: 1.0
      epsilon_end: 0.0
      needs: stages/train_controller.py
    dream:
      episodes: 40
      epsilon_decay: 20
      replay_ratio: 0.25
      epsilon_end: 0.05
      needs: data/mdn.h5
    mixed:
      episodes: 8
      epsilon_decay: 4
      replay_ratio: 1.0
      epsilon_end: 0.0
      needs: stages/train_controller.py

dream:
  rollouts: 2
  steps: 3
  temperature: 1.0

evaluate:
  runs: 2
  episodes: 10
  split: all
  seed: 1000
