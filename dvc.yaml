stages:
  generate-images:
    cmd: >-
      wmhri generate-images --per-state ${generate-images.per_state}
      --size ${generate-images.size} --val-fraction ${generate-images.val_fraction}
      --seed ${generate-images.seed}
    deps:
      - stages/generate_images.py
      - wmhri/render.py
      - wmhri/scenes.py
      - wmhri/artefacts.py
      - wmhri/task.py
    params:
      - generate-images
    outs:
      - data/images.h5
    plots:
      - data/plots/images.png:
          cache: false
