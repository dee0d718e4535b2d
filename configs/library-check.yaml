# A quick check of the shipped models on library test items, ~30 min on 2 CPU cores where the
# library's own evaluation references take ~12 h: the first test item of every library scene at
# 128x128 (the same perturbation as library.yaml's test item 0: a space numbers its items train,
# validation, test, and 25 = library.yaml's 24 + 1 come before it), with references traced to 4%
# of each item's 64-spp input error, at most 4096 spp (~3 min each), instead of 0.3% and 32768.
# Floors are then near the best methods' error: the report marks those cells "at floor", and its
# floor-corrected relMSE and paired comparisons (fine-tuned against stock, same items) carry the
# result; one item per scene is a check, not a ranking. `mcdp evaluate configs/library-check.yaml`
# renders its test items (an evaluation renders only validation and test items; none of the
# first here: the models were chosen on the library's) and scores OIDN's modes and the shipped
# models on them (NFOR and the classical baselines, and the stability suite, are left to the
# library evaluation).
kind: run_config
extends: library.yaml
name: library-check
dataset:
  spaces:
    - {space: perturbations/living_room.yaml, train_count: 25, validation_count: 0, test_count: 1}
    - {space: perturbations/bathroom.yaml, train_count: 25, validation_count: 0, test_count: 1}
    - {space: perturbations/kitchen.yaml, train_count: 25, validation_count: 0, test_count: 1}
    - {space: perturbations/courtyard.yaml, train_count: 25, validation_count: 0, test_count: 1}
    - {space: perturbations/glass_still_life.yaml, train_count: 25, validation_count: 0, test_count: 1}
    - {space: perturbations/reading_room.yaml, train_count: 0, validation_count: 0, test_count: 1}
  render:
    width: 128
    height: 128
    spp_ladder: [1, 2, 4, 8, 16, 32]
    max_depth: 8
    reference: {kind: nfor, nfor_spp_factor: 2, input_fraction: 0.04, max_spp: 4096}
evaluation:
  methods: ["noisy", "oidn-*", "library-*"]
  models:
    - {name: library-rt-hdr-alb-nrm, path: ../models/library-rt-hdr-alb-nrm.pt}
    - {name: library-rt-hdr-alb-nrm-small, path: ../models/library-rt-hdr-alb-nrm-small.pt}
    - {name: library-rt-hdr, path: ../models/library-rt-hdr.pt}
    - {name: library-full, path: ../models/library-full.pt}
    - {name: library-albedo-normal, path: ../models/library-albedo-normal.pt}
  stability: {enabled: false}
  model_sweep: {enabled: false}
