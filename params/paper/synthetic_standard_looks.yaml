# The comparison recipe on the training worlds' standard looks (the shipped checkpoint's stage-1 data,
# data/sim_train): the reference for what the widened looks of params/paper/synthetic.yaml change.
# Data: ganav sim dataset --out data/sim_train --n 1600 --seed 1000 --width 640 --height 480
name: synthetic_standard_looks
base_recipe: params/train/synthetic_r16.yaml
out_dir: runs/paper_standard_looks
results_dir: docs/paper/runs_standard_looks
rows:
  r16: [0]
  segformer: [0]
test_sets:
  held_out: {dataset: rugd, root: data/sim_test, split: all}     # ganav sim dataset --seed 9000 (docs/training.md)
  shifted: {dataset: rugd, root: data/sim_shift, split: all}     # the same frames with --shift (docs/simulation.md)
