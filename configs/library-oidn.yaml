# OIDN's own networks fine-tuned on the library dataset: models/library-rt-hdr*.pt (none ships
# yet: docs/oidn-training.md). `mcdp models retrain --oidn NETWORK` fine-tunes one from OIDN's
# shipped weights (without options: every model, these and the KPCN ones). This config extends library.yaml: the same name, so the same store and
# patches (its training and validation items), and its evaluation; only the training differs.
kind: run_config
extends: library.yaml
training:
  init_from: oidn:rt_hdr_alb_nrm   # per shipped network: mcdp models retrain --oidn NETWORK
  loss: l1_msssim                  # OIDN's own loss, on its transferred image
  learning_rate: 1.0e-4            # Adam, cosine to 0, keeping the weights' moving average (OIDN_DEFAULTS;
  ema_decay: 0.99                  # docs/oidn-training.md)
  steps: 400
  batch_size: 8
  validate_every: 100              # step 0 is stock OIDN: best.pt is never worse on validation
  checkpoint_every: 100
  device: auto
  seed: 0
