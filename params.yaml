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
