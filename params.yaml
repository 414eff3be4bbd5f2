# One section per stage; dvc.yaml passes these to the CLI, whose defaults agree (tested).
generate-images:
  per_state: 100
  size: 64
  val_fraction: 0.2
  seed: 0
