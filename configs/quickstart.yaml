# `make demo`: the whole pipeline on the embedded default (local Prefect, built-in scene, CPU).
kind: run_config
name: quickstart
work_dir: ../runs  # relative paths (work_dir, spaces) resolve against this file's directory
dataset:
  space: perturbations/living_room.yaml
  render:
    width: 64
    height: 64
    spp_ladder: [1, 2, 4, 8, 16, 32]   # per half buffer: full estimates at 2..64 spp
    max_depth: 8
    reference:  # training items: NFOR-style (the default)
      input_fraction: 0.008  # validation and test items: traced in halves until their own error is 0.8% of
      max_spp: 32768         # the item's 64-spp input error; the best methods remove 7-12x of it here, so
                             # the reference stays under 10% of their error (docs/evaluation.md); ~2 min each
  train_count: 6
  validation_count: 1   # early stopping, best checkpoint, model-size selection
  test_count: 2         # the report's tables and charts
patches:
  size: 32
  per_item: 24
  seed: 0
training:                 # fine-tune OIDN's own colour + albedo + normal network (its shipped weights) on this
  init_from: oidn:rt_hdr_alb_nrm   # scene: Adam at 1e-4, OIDN's loss (L1 + MS-SSIM) and the weights' moving
                                   # average (ema_decay 0.99) by default; step 0 is
  steps: 400                       # validated, so the model is never worse on validation than stock OIDN
  batch_size: 8
  validate_every: 100
  device: auto
  seed: 0
evaluation:
  timing_repeats: 5
  methods: ["*"]          # noisy, Gaussian, NL-means, NFOR, every OIDN mode, the run's model
  model_sweep:            # "model no more than a scene needs": smallest model within 2% of the best
    enabled: true
    blocks: [1, 2]
    channels: [8, 16]
    kernel_sizes: [3, 5]
    steps: 100
    tolerance: 0.02
