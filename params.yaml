# The single source of parameter values: dvc.yaml passes them to the CLI, and the CLI's own
# defaults agree with them (tests/test_params.py). One section per part of the system.
seed: 0  # every stage's --seed; sweep it with `dvc exp run --queue -S seed=1`

images:  # generate-images
  per_state: 100
  size: 64
  val_fraction: 0.2

vae:  # train-vae
  latent: 4
  beta: 1.0
  epochs: 60
  batch_size: 32
  lr: 0.001

collect:  # collect
  episodes: 500
  policy: oracle-epsilon
  epsilon: 0.25

mdn:  # train-mdn
  components: 48
  hidden: 128
  epochs: 80
  batch_size: 64
  lr: 0.002
  val_fraction: 0.2

controller:  # train-controller (C), shared by the three sources
  hidden: 64
  gamma: 0.9
  lr: 0.003
  batch_size: 256
  target_every: 100
  temperature: 1.0
  parallel: 32
  imagined_per_real: 6
  imagine_until: 0.6  # mixed: after this fraction of the episodes, real steps only
  model_epochs: 10
  sources:  # what differs by source; `needs` is the stage's extra dependency
    real:
      episodes: 1000
      epsilon_decay: 200
      replay_ratio: 1.0
      epsilon_end: 0.0
      needs: stages/train_controller.py  # learns from the env alone
    dream:
      episodes: 1000
      epsilon_decay: 300
      replay_ratio: 0.25
      epsilon_end: 0.05
      needs: data/mdn.h5  # learns inside M alone
    mixed:
      episodes: 150
      epsilon_decay: 30
      replay_ratio: 1.0
      epsilon_end: 0.0
      needs: stages/train_controller.py  # learns its own M online

dream:  # dream (the Fig. 2 rollouts)
  rollouts: 6
  steps: 8
  temperature: 1.0

evaluate:  # evaluate (the paper's 10 x 100 protocol)
  runs: 10
  episodes: 100
  split: all
  seed: 1000
