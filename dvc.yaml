# The pipeline. Every stage lists the code it imports (tests/test_params.py checks it) and
# only its own params. Controllers run once per seed in `seeds` (a DVC matrix); `report`
# sums them up. train-controller reads its settings from params.yaml itself (--params):
# a matrix cannot pick `controller.sources.<source>` by a matrix value in a command line.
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
  - data/plots/results.png
  - data/plots/images.png
  - data/plots/test-images.png
  - data/plots/vae_recon.png
  - data/plots/vae_latents.png
  - data/plots/dreams.png

stages:
  generate-images:
    cmd: >-
      wmhri generate-images --task ${task} --style ${images.style} --per-state ${images.per_state}
      --size ${images.size} --val-fraction ${images.val_fraction} --seed ${seed}
    deps:
      - stages/_options.py
      - stages/generate_images.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/env.py
      - wmhri/params.py
      - wmhri/photo.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/styles.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
    params:
      - task
      - seed
      - images.style
      - images.per_state
      - images.size
      - images.val_fraction
    outs:
      - data/images.h5
    plots:
      - data/plots/images.png

  generate-test-images:  # the test bank: its own seed, read by evaluate only
    cmd: >-
      wmhri generate-images --task ${task} --style ${images.style} --per-state ${images.per_state}
      --size ${images.size} --val-fraction ${images.val_fraction} --seed ${images.test_seed} --role test
      --out data/test-images.h5 --plot data/plots/test-images.png
    deps:
      - stages/_options.py
      - stages/generate_images.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/env.py
      - wmhri/params.py
      - wmhri/photo.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/styles.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
    params:
      - task
      - images
    outs:
      - data/test-images.h5
    plots:
      - data/plots/test-images.png

  train-vae:
    cmd: >-
      wmhri train-vae --latent ${vae.latent} --beta ${vae.beta} --objective ${vae.objective}
      --interact ${vae.interact} --head-batch ${vae.head_batch} --balance ${vae.balance}
      --epochs ${vae.epochs}
      --batch-size ${vae.batch_size} --lr ${vae.lr} --min-probe ${vae.min_probe} --seed ${seed}
      --rounds ${vae.rounds} --round-episodes ${vae.round_episodes}
      --round-epsilon-floor ${vae.round_epsilon_floor} --copies ${vae.copies}
    deps:
      - data/images.h5
      - stages/_options.py
      - stages/train_vae.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/augment.py
      - wmhri/checkpoints.py
      - wmhri/controller.py
      - wmhri/env.py
      - wmhri/explore.py
      - wmhri/optim.py
      - wmhri/params.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/rollout.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
      - wmhri/training.py
      - wmhri/vision.py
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
      - data/plots/vae_latents.png

  collect:
    cmd: >-
      wmhri collect --episodes ${collect.episodes} --policy ${collect.policy}
      --epsilon ${collect.epsilon} --epsilon-floor ${collect.epsilon_floor} --task ${task}
      --seed ${seed}
    deps:
      - data/images.h5
      - data/vae.h5
      - stages/_options.py
      - stages/_shared.py
      - stages/collect.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/augment.py
      - wmhri/checkpoints.py
      - wmhri/controller.py
      - wmhri/env.py
      - wmhri/optim.py
      - wmhri/params.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/rollout.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
      - wmhri/training.py
      - wmhri/vision.py
    params:
      - task
      - seed
      - collect
    outs:
      - data/transitions.h5
    metrics:
      - data/metrics/collect.json:
          cache: false

  iterate:  # World Models' iterative procedure: a stage per entry of iterate.rounds (none
    # by default); train-mdn then learns from the last round's transitions (mdn.transitions)
    foreach: ${iterate.rounds}
    do:
      cmd: >-
        wmhri iterate --rounds ${item} --out data/iterate/${item} --episodes ${iterate.episodes}
        --epsilon ${iterate.epsilon} --imagined-episodes ${iterate.imagined_episodes}
        --epsilon-decay ${iterate.epsilon_decay}
        --first-imagined-episodes ${iterate.first_imagined_episodes}
        --first-epsilon-decay ${iterate.first_epsilon_decay} --optimism ${iterate.optimism}
        --params params.yaml --seed ${seed}
      deps:
        - data/images.h5
        - data/vae.h5
        - data/transitions.h5
        - stages/_mdn.py
        - stages/_options.py
        - stages/_shared.py
        - stages/iterate.py
        - stages/recollect.py
        - stages/train_controller.py
        - stages/train_mdn.py
        - wmhri/artefacts.py
        - wmhri/atomic.py
        - wmhri/augment.py
        - wmhri/checkpoints.py
        - wmhri/controller.py
        - wmhri/dropout.py
        - wmhri/dyna.py
        - wmhri/ensemble.py
        - wmhri/env.py
        - wmhri/evaluation.py
        - wmhri/fast_members.py
        - wmhri/fast_step.py
        - wmhri/fidelity.py
        - wmhri/floor.py
        - wmhri/imagination.py
        - wmhri/known.py
        - wmhri/learn.py
        - wmhri/learn_model.py
        - wmhri/model.py
        - wmhri/model_policy.py
        - wmhri/optim.py
        - wmhri/params.py
        - wmhri/planning.py
        - wmhri/plots.py
        - wmhri/render.py
        - wmhri/rnn.py
        - wmhri/rollout.py
        - wmhri/runtime.py
        - wmhri/scenes.py
        - wmhri/sources.py
        - wmhri/task.py
        - wmhri/tasks/__init__.py
        - wmhri/tasks/memory.py
        - wmhri/tasks/sequence.py
        - wmhri/training.py
        - wmhri/vision.py
      params:
        - task
        - seed
        - iterate
        - mdn.components
        - mdn.hidden
        - mdn.epochs
        - mdn.batch_size
        - mdn.lr
        - mdn.val_fraction
        - mdn.fit_on
        - mdn.balance
        - mdn.ensemble
        - mdn.uncertainty
        - mdn.dropout
        - mdn.resample
        - mdn.arch
        - mdn.rnn_state
        - controller
      outs:
        - data/iterate/${item}

  train-mdn:
    cmd: >-
      wmhri train-mdn --components ${mdn.components} --hidden ${mdn.hidden}
      --epochs ${mdn.epochs} --batch-size ${mdn.batch_size} --lr ${mdn.lr}
      --val-fraction ${mdn.val_fraction} --fit-on ${mdn.fit_on}
      --balance ${mdn.balance} --ensemble ${mdn.ensemble}
      --uncertainty ${mdn.uncertainty} --dropout ${mdn.dropout} --resample ${mdn.resample}
      --arch ${mdn.arch} --rnn-state ${mdn.rnn_state} --min-any-action ${mdn.min_any_action}
      --min-margin ${mdn.min_margin}
      --transitions ${mdn.transitions} --seed ${seed}
    deps:
      - ${mdn.transitions}
      - data/vae.h5
      - data/images.h5
      - stages/_mdn.py
      - stages/_options.py
      - stages/_shared.py
      - stages/train_mdn.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/augment.py
      - wmhri/checkpoints.py
      - wmhri/controller.py
      - wmhri/dropout.py
      - wmhri/ensemble.py
      - wmhri/env.py
      - wmhri/fast_members.py
      - wmhri/fast_step.py
      - wmhri/fidelity.py
      - wmhri/floor.py
      - wmhri/learn_model.py
      - wmhri/model.py
      - wmhri/model_policy.py
      - wmhri/optim.py
      - wmhri/params.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/rnn.py
      - wmhri/rollout.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
      - wmhri/training.py
      - wmhri/vision.py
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

  train-controller:  # the sources that act in the env (mixed grows its own M online; with
    # mdn.arch rnn it imagines in data/mdn.h5, so controller.sources.mixed.needs names it)
    matrix:
      source: [mixed, baseline]
      seed: ${seeds}
    cmd: wmhri train-controller --params params.yaml --source ${item.source} --seed ${item.seed}
    deps:
      - data/images.h5
      - data/vae.h5
      - ${controller.sources.mixed.needs}
      - stages/_mdn.py
      - stages/_options.py
      - stages/_shared.py
      - stages/train_controller.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/augment.py
      - wmhri/checkpoints.py
      - wmhri/controller.py
      - wmhri/dropout.py
      - wmhri/dyna.py
      - wmhri/ensemble.py
      - wmhri/env.py
      - wmhri/evaluation.py
      - wmhri/fast_members.py
      - wmhri/fast_step.py
      - wmhri/imagination.py
      - wmhri/known.py
      - wmhri/learn.py
      - wmhri/model.py
      - wmhri/optim.py
      - wmhri/params.py
      - wmhri/planning.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/rnn.py
      - wmhri/rollout.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/sources.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
      - wmhri/training.py
      - wmhri/vision.py
    params:
        - task
        - mdn.arch
        - controller.hidden
        - controller.gamma
        - controller.lr
        - controller.batch_size
        - controller.target_every
        - controller.temperature
        - controller.parallel
        - controller.imagined_per_real
        - controller.model_epochs
        - controller.model_refit_steps
        - controller.model_batch_size
        - controller.model_lr
        - controller.model_ensemble
        - controller.model_uncertainty
        - controller.gate_quantile
        - controller.imagine_epsilon
        - controller.act_plan
        - controller.act_plan_samples
        - controller.input_noise
        - controller.restarts
        - controller.imagined_reward
        - controller.probe_every
        - controller.sources.${item.source}
    outs:
      - data/controllers/${item.source}-${item.seed}.h5
    metrics:
      - data/metrics/controllers/${item.source}-${item.seed}.json:
          cache: false
    plots:
      - data/plots/controllers/${item.source}-${item.seed}.csv:
          cache: false

  train-controller-real:  # learns from the env alone; with mdn.arch rnn C reads M's h, and
    # controller.sources.real.needs must then be data/mdn.h5 (train-controller checks it)
    matrix:
      seed: ${seeds}
    cmd: wmhri train-controller --params params.yaml --source real --seed ${item.seed}
    deps:
      - data/images.h5
      - data/vae.h5
      - ${controller.sources.real.needs}
      - stages/_mdn.py
      - stages/_options.py
      - stages/_shared.py
      - stages/train_controller.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/augment.py
      - wmhri/checkpoints.py
      - wmhri/controller.py
      - wmhri/dropout.py
      - wmhri/dyna.py
      - wmhri/ensemble.py
      - wmhri/env.py
      - wmhri/evaluation.py
      - wmhri/fast_members.py
      - wmhri/fast_step.py
      - wmhri/imagination.py
      - wmhri/known.py
      - wmhri/learn.py
      - wmhri/model.py
      - wmhri/optim.py
      - wmhri/params.py
      - wmhri/planning.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/rnn.py
      - wmhri/rollout.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/sources.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
      - wmhri/training.py
      - wmhri/vision.py
    params:
        - task
        - mdn.arch
        - controller.hidden
        - controller.gamma
        - controller.lr
        - controller.batch_size
        - controller.target_every
        - controller.temperature
        - controller.parallel
        - controller.imagined_per_real
        - controller.model_epochs
        - controller.model_refit_steps
        - controller.model_batch_size
        - controller.model_lr
        - controller.model_ensemble
        - controller.model_uncertainty
        - controller.gate_quantile
        - controller.imagine_epsilon
        - controller.act_plan
        - controller.act_plan_samples
        - controller.input_noise
        - controller.restarts
        - controller.imagined_reward
        - controller.probe_every
        - controller.sources.real
    outs:
      - data/controllers/real-${item.seed}.h5
    metrics:
      - data/metrics/controllers/real-${item.seed}.json:
          cache: false
    plots:
      - data/plots/controllers/real-${item.seed}.csv:
          cache: false

  train-controller-dream:  # learns inside M alone: no real interaction
    matrix:
      seed: ${seeds}
    cmd: >-
      wmhri train-controller --params params.yaml --source dream --seed ${item.seed}
      --transitions ${mdn.transitions}
    deps:
      - data/images.h5
      - data/vae.h5
      - data/mdn.h5
      - ${mdn.transitions}
      - stages/_mdn.py
      - stages/_options.py
      - stages/_shared.py
      - stages/train_controller.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/augment.py
      - wmhri/checkpoints.py
      - wmhri/controller.py
      - wmhri/dropout.py
      - wmhri/dyna.py
      - wmhri/ensemble.py
      - wmhri/env.py
      - wmhri/evaluation.py
      - wmhri/fast_members.py
      - wmhri/fast_step.py
      - wmhri/imagination.py
      - wmhri/known.py
      - wmhri/learn.py
      - wmhri/model.py
      - wmhri/optim.py
      - wmhri/params.py
      - wmhri/planning.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/rnn.py
      - wmhri/rollout.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/sources.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
      - wmhri/training.py
      - wmhri/vision.py
    params:
      - task
      - mdn.arch
      - controller.hidden
      - controller.gamma
      - controller.lr
      - controller.batch_size
      - controller.target_every
      - controller.temperature
      - controller.parallel
      - controller.imagined_per_real
      - controller.model_epochs
      - controller.model_refit_steps
      - controller.model_batch_size
      - controller.model_lr
      - controller.model_ensemble
      - controller.model_uncertainty
      - controller.gate_quantile
      - controller.imagine_epsilon
      - controller.act_plan
      - controller.act_plan_samples
      - controller.input_noise
      - controller.restarts
      - controller.imagined_reward
      - controller.probe_every
      - controller.sources.dream
    outs:
      - data/controllers/dream-${item.seed}.h5
    metrics:
      - data/metrics/controllers/dream-${item.seed}.json:
          cache: false
    plots:
      - data/plots/controllers/dream-${item.seed}.csv:
          cache: false

  evaluate:  # every controller of every seed, in one process (one start-up, V and banks
    # loaded once); a change reruns all 20 evaluations, about 1 s of work each
    cmd: wmhri evaluate --params params.yaml --own-images data/images.h5
    deps:
      - data/controllers
      - data/test-images.h5
      - data/images.h5
      - data/vae.h5
      - data/mdn.h5  # read when evaluate.plan > 0, or when C reads a recurrent M's h
      - stages/_mdn.py
      - stages/_options.py
      - stages/_shared.py
      - stages/evaluate.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/augment.py
      - wmhri/checkpoints.py
      - wmhri/controller.py
      - wmhri/dropout.py
      - wmhri/ensemble.py
      - wmhri/env.py
      - wmhri/evaluation.py
      - wmhri/fast_members.py
      - wmhri/fast_step.py
      - wmhri/imagination.py
      - wmhri/known.py
      - wmhri/model.py
      - wmhri/optim.py
      - wmhri/params.py
      - wmhri/planning.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/rnn.py
      - wmhri/rollout.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/sources.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
      - wmhri/training.py
      - wmhri/vision.py
    params:
      - evaluate
      - seeds
      - controller.sources
    outs:
      - data/metrics/evaluate:
          cache: false

  dream:
    cmd: >-
      wmhri dream --rollouts ${dream.rollouts} --steps ${dream.steps}
      --temperature ${dream.temperature} --seed ${seed}
      --controller data/controllers/dream-${seeds.0}.h5
    deps:
      - data/controllers/dream-${seeds.0}.h5
      - data/mdn.h5
      - data/vae.h5
      - data/images.h5
      - stages/_mdn.py
      - stages/_options.py
      - stages/_shared.py
      - stages/dream.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/augment.py
      - wmhri/checkpoints.py
      - wmhri/controller.py
      - wmhri/dropout.py
      - wmhri/ensemble.py
      - wmhri/env.py
      - wmhri/fast_members.py
      - wmhri/fast_step.py
      - wmhri/imagination.py
      - wmhri/known.py
      - wmhri/model.py
      - wmhri/optim.py
      - wmhri/params.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/rnn.py
      - wmhri/rollout.py
      - wmhri/runtime.py
      - wmhri/scenes.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
      - wmhri/training.py
      - wmhri/vision.py
    params:
      - seed
      - dream
    outs:
      - data/dreams.h5
    plots:
      - data/plots/dreams.png

  report:  # last: every seed's evaluation and curve -> results.json, results.md, results.png
    cmd: wmhri report --params params.yaml
    deps:
      - data/metrics/collect.json
      - ${mdn.transitions}  # iterate's: recollect's totals beside it are M's data
      - data/metrics/evaluate
      - data/metrics/controllers
      - data/plots/controllers
      - stages/report.py
      - wmhri/artefacts.py
      - wmhri/atomic.py
      - wmhri/env.py
      - wmhri/params.py
      - wmhri/plots.py
      - wmhri/render.py
      - wmhri/report.py
      - wmhri/task.py
      - wmhri/tasks/__init__.py
      - wmhri/tasks/memory.py
      - wmhri/tasks/sequence.py
    params:
      - seeds
      - tuning_seeds
      - collect.policy
      - mdn.transitions
      - controller.sources
      - evaluate
      - report
    metrics:
      - data/metrics/results.json:
          cache: false
    outs:
      - data/results.md:
          cache: false
    plots:
      - data/plots/results.png
