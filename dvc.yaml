plots:
  - VAE loss per epoch:
      template: linear
      x: epoch
      y:
        data/plots/vae_loss.csv: [train_loss, val_loss]
  - MDN loss per epoch:
      template: linear
      x: epoch
      y:
        data/plots/mdn_loss.csv: [train_loss, val_loss]
  - data/plots/images.png
  - data/plots/vae_recon.png

stages:
  generate-images:
    cmd: >-
      wmhri generate-images --per-state ${images.per_state} --size ${images.size}
      --val-fraction ${images.val_fraction} --seed ${seed}
    deps:
      - stages/generate_images.py
      - wmhri/render.py
      - wmhri/scenes.py
      - wmhri/artefacts.py
      - wmhri/task.py
    params:
      - seed
      - images
    outs:
      - data/images.h5
    plots:
      - data/plots/images.png:
          cache: false

  train-vae:
    cmd: >-
      wmhri train-vae --latent ${vae.latent} --beta ${vae.beta} --epochs ${vae.epochs}
      --batch-size ${vae.batch_size} --lr ${vae.lr} --seed ${seed}
    deps:
      - data/images.h5
      - stages/train_vae.py
      - wmhri/vision.py
      - wmhri/training.py
      - wmhri/checkpoints.py
      - wmhri/modelio.py
      - wmhri/artefacts.py
    params:
      - seed
      - vae
    outs:
      - data/vae.h5
    metrics:
      - data/metrics/vae.json:
          cache: false
    plots:
      - data/plots/vae_loss.csv:
          cache: false
      - data/plots/vae_recon.png:
          cache: false

  collect:
    cmd: >-
      wmhri collect --episodes ${collect.episodes} --policy ${collect.policy}
      --epsilon ${collect.epsilon} --seed ${seed}
    deps:
      - data/images.h5
      - data/vae.h5
      - stages/collect.py
      - wmhri/rollout.py
      - wmhri/env.py
      - wmhri/task.py
      - wmhri/controller.py
      - wmhri/vision.py
    params:
      - seed
      - collect
    outs:
      - data/transitions.h5

  train-mdn:
    cmd: >-
      wmhri train-mdn --components ${mdn.components} --hidden ${mdn.hidden}
      --epochs ${mdn.epochs} --batch-size ${mdn.batch_size} --lr ${mdn.lr}
      --val-fraction ${mdn.val_fraction} --seed ${seed}
    deps:
      - data/transitions.h5
      - data/vae.h5
      - data/images.h5
      - stages/train_mdn.py
      - wmhri/model.py
      - wmhri/training.py
      - wmhri/checkpoints.py
    params:
      - seed
      - mdn
    outs:
      - data/mdn.h5
    metrics:
      - data/metrics/mdn.json:
          cache: false
    plots:
      - data/plots/mdn_loss.csv:
          cache: false
      - data/plots/mdn_fidelity.json:
          cache: false
          x: pair
          y: tv
          template: bar_horizontal
