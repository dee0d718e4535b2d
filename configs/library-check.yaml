# A quick check of the shipped models on library test items, ~25 min on 2 CPU cores where the
# library's own evaluation references take ~12 h: the first two test items of every library
# scene at 128x128 (the same perturbations as library.yaml's test items 0 and 1: a space numbers
# its items train, validation, test, and 25 = library.yaml's 24 + 1 come before them), with
# references traced to 4% of each item's 64-spp input error, at most 4096 spp (~2 min each),
# instead of 0.3% and 32768. Floors
# are then near the best methods' error: the report marks those cells "at floor", and its
# floor-corrected relMSE and paired comparisons (fine-tuned against stock, same items) carry
# the result. `mcdp evaluate configs/library-check.yaml` renders its test items (an evaluation
# renders only validation and test items; none of the first here: the models were chosen on the
# library's) and ranks library.yaml's evaluation models on them.
kind: run_config
extends: library.yaml
name: library-check
dataset:
  spaces:
    - {space: perturbations/living_room.yaml, train_count: 25, validation_count: 0, test_count: 2}
    - {space: perturbations/bathroom.yaml, train_count: 25, validation_count: 0, test_count: 2}
    - {space: perturbations/kitchen.yaml, train_count: 25, validation_count: 0, test_count: 2}
    - {space: perturbations/courtyard.yaml, train_count: 25, validation_count: 0, test_count: 2}
    - {space: perturbations/glass_still_life.yaml, train_count: 25, validation_count: 0, test_count: 2}
    - {space: perturbations/reading_room.yaml, train_count: 0, validation_count: 0, test_count: 2}
  render:
    width: 128
    height: 128
    spp_ladder: [1, 2, 4, 8, 16, 32]
    max_depth: 8
    reference: {kind: nfor, nfor_spp_factor: 2, input_fraction: 0.04, max_spp: 4096}
