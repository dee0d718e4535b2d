# The library dataset: every built-in scene at 128x128, the training set of the shipped models.
# `mcdp run configs/library.yaml --until dataset` renders it (resumable; on one process per core).
# Five scenes are trained on (train items), selected on (validation items) and reported on (8 test
# items each: enough for paired intervals, docs/evaluation.md); reading_room contributes only 4 test
# items: the scene no library model has seen. A store rendered with the earlier 4 test items per
# scene is refused (items are numbered space by space): render these counts into a new store.
kind: run_config
name: library
work_dir: ../runs
dataset:
  spaces:
    - {space: perturbations/living_room.yaml, train_count: 24, validation_count: 1, test_count: 8}
    - {space: perturbations/bathroom.yaml, train_count: 24, validation_count: 1, test_count: 8}
    - {space: perturbations/kitchen.yaml, train_count: 24, validation_count: 1, test_count: 8}
    - {space: perturbations/courtyard.yaml, train_count: 24, validation_count: 1, test_count: 8}
    - {space: perturbations/glass_still_life.yaml, train_count: 24, validation_count: 1, test_count: 8}
    - {space: perturbations/reading_room.yaml, train_count: 0, validation_count: 0, test_count: 4}
  render:
    width: 128
    height: 128
    spp_ladder: [1, 2, 4, 8, 16, 32]   # per half buffer: full estimates at 2..64 spp
    max_depth: 8
    reference:
      kind: nfor                # training items: NFOR of two fresh halves at 2x the top rung
      nfor_spp_factor: 2        # (i.e. 2x the top rung's 64 spp; cost and error: benchmarks/references.py)
      # validation and test items: path traced at 128x128 in two halves until their own estimated
      # relMSE is below 0.3% of the item's 64-spp input relMSE: the best method removes at most ~35x
      # of that error in the library scenes (bathroom), so the reference stays near 10% of the best
      # method's error, checked per cell by the evaluation ("at floor" where missed). Up to ~15 min per
      # item on 2 CPU cores at the 32768-spp cap (measured: 64x64 at 32768 spp in 230 s), so up to
      # ~12 h for the 49 items; minutes on a GPU.
      input_fraction: 0.003
      # validation items only select checkpoints and compare models on the same items (their floor is
      # an offset they share): 2% of the input error, at most 4096 spp (~4 min each at 128x128 on 2
      # CPU cores; at the 32768 cap the bathroom's had not finished after 32 min)
      validation_fraction: 0.02
      validation_max_spp: 4096
      max_spp: 32768
patches:
  size: 64
  per_item: 8
  seed: 0
training:                 # chosen by measurement: docs/results.md (ablation) and the closing notes
  backbone: unet            # OIDN's U-Net widths, kernel prediction on top
  channels: 32
  kernel_size: 11
  loss: mape
  steps: 6000
  batch_size: 8
  learning_rate: 0.001
  validate_every: 500       # on the validation items (one per library scene): best.pt, early stopping
  early_stopping_patience: 6
  checkpoint_every: 500
  device: auto
  seed: 0
evaluation:
  methods: ["*"]
  models:                 # the shipped models; per scene the report chooses the fastest within 5% of the best
    - {name: library-full, path: ../models/library-full.pt}
    - {name: library-albedo-normal, path: ../models/library-albedo-normal.pt}
  stability: {enabled: true}
  model_sweep: {enabled: false}
