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
  - Controller success (20-episode rate) against real env steps:
      template: linear
      x: real_steps
      y:
        data/plots/controller-real.csv: success_rate20
        data/plots/controller-mixed.csv: success_rate20
        data/plots/controller-dream.csv: success_rate20
  - Controller return per training episode:
      template: linear
      x: episode
      y:
        data/plots/controller-real.csv: return
        data/plots/controller-mixed.csv: return
        data/plots/controller-dream.csv: return
  - data/plots/images.png
  - data/plots/vae_recon.png
  - data/plots/dreams.png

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
      - wmhri/plots.py
      - wmhri/atomic.py
    params:
      - seed
      - images
    outs:
      - data/images.h5
    plots:
      - data/plots/images.png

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
      - wmhri/plots.py
      - stages/_options.py
      - wmhri/atomic.py
      - wmhri/controller.py
      - wmhri/model.py
      - wmhri/optim.py
      - wmhri/task.py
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
      - data/plots/vae_recon.png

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
      - stages/_shared.py
      - wmhri/artefacts.py
      - wmhri/checkpoints.py
      - stages/_options.py
      - wmhri/atomic.py
      - wmhri/model.py
      - wmhri/modelio.py
      - wmhri/optim.py
      - wmhri/render.py
      - wmhri/training.py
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
      - stages/_shared.py
      - wmhri/plots.py
      - wmhri/vision.py
      - wmhri/artefacts.py
      - stages/_options.py
      - wmhri/atomic.py
      - wmhri/controller.py
      - wmhri/env.py
      - wmhri/modelio.py
      - wmhri/optim.py
      - wmhri/render.py
      - wmhri/task.py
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

  train-controller:
    foreach: ${controller.sources}
    do:
      cmd: >-
        wmhri train-controller --source ${key} --episodes ${item.episodes}
        --epsilon-decay ${item.epsilon_decay} --hidden ${controller.hidden}
        --gamma ${controller.gamma} --lr ${controller.lr} --batch-size ${controller.batch_size}
        --replay-ratio ${item.replay_ratio} --epsilon-end ${item.epsilon_end} --target-every ${controller.target_every}
        --temperature ${controller.temperature} --parallel ${controller.parallel}
        --imagined-per-real ${controller.imagined_per_real} --imagine-until ${controller.imagine_until}
        --model-epochs ${controller.model_epochs} --seed ${seed}
      deps:
        - data/images.h5
        - data/vae.h5
        - ${item.needs}
        - stages/train_controller.py
        - stages/_shared.py
        - wmhri/controller.py
        - wmhri/imagination.py
        - wmhri/rollout.py
        - wmhri/model.py
        - wmhri/env.py
        - wmhri/task.py
        - wmhri/plots.py
        - wmhri/training.py
        - wmhri/vision.py
        - wmhri/checkpoints.py
        - wmhri/artefacts.py
        - stages/_options.py
        - wmhri/atomic.py
        - wmhri/modelio.py
        - wmhri/optim.py
        - wmhri/render.py
      params:
        - seed
        - controller.hidden
        - controller.gamma
        - controller.lr
        - controller.batch_size
        - controller.target_every
        - controller.temperature
        - controller.parallel
        - controller.imagined_per_real
        - controller.imagine_until
        - controller.model_epochs
        - controller.sources.${key}
      outs:
        - data/controller-${key}.h5
      metrics:
        - data/metrics/controller-${key}.json:
            cache: false
      plots:
        - data/plots/controller-${key}.csv:
            cache: false

  evaluate:
    foreach: [real, dream, mixed]
    do:
      cmd: >-
        wmhri evaluate --source ${item} --runs ${evaluate.runs}
        --episodes ${evaluate.episodes} --split ${evaluate.split} --seed ${evaluate.seed}
      deps:
        - data/controller-${item}.h5
        - data/images.h5
        - data/vae.h5
        - stages/evaluate.py
        - wmhri/evaluation.py
        - wmhri/rollout.py
        - wmhri/env.py
        - stages/_shared.py
        - wmhri/controller.py
        - wmhri/checkpoints.py
        - wmhri/vision.py
        - wmhri/plots.py
        - stages/_options.py
        - wmhri/artefacts.py
        - wmhri/atomic.py
        - wmhri/imagination.py
        - wmhri/model.py
        - wmhri/modelio.py
        - wmhri/optim.py
        - wmhri/render.py
        - wmhri/task.py
        - wmhri/training.py
      params:
        - evaluate
      metrics:
        - data/metrics/evaluate-${item}.json:
            cache: false

  dream:
    cmd: >-
      wmhri dream --rollouts ${dream.rollouts} --steps ${dream.steps}
      --temperature ${dream.temperature} --seed ${seed}
    deps:
      - data/controller-dream.h5
      - data/mdn.h5
      - data/vae.h5
      - data/images.h5
      - stages/dream.py
      - wmhri/model.py
      - wmhri/vision.py
      - stages/_shared.py
      - wmhri/plots.py
      - wmhri/checkpoints.py
      - wmhri/artefacts.py
      - stages/_options.py
      - wmhri/atomic.py
      - wmhri/controller.py
      - wmhri/env.py
      - wmhri/modelio.py
      - wmhri/optim.py
      - wmhri/render.py
      - wmhri/task.py
      - wmhri/training.py
    params:
      - seed
      - dream
    outs:
      - data/dreams.h5
    plots:
      - data/plots/dreams.png
