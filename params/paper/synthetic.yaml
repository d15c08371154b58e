# The paper's comparisons (Guan et al., RA-L 2022) on the synthetic worlds. Every row trains with one
# recipe, the shipped checkpoint's stage 1 (grouping rugd_6_sim, 192 x 256 crops, batch 8, lr 0.02,
# 2000 iterations, images rescaled around 320 x 240); only the network, or the GA loss, differs.
# rows: row -> seeds (the row names are fixed: see `ganav bench paper --help`). Three seeds where the
# paper's central claims rest (linear fusion, GA-Nav-r16, SegFormer-B0), one elsewhere.
# About 40 minutes per run on a 2-core CPU (r8 longer): the whole plan is ~15 CPU hours, minutes on a GPU.
name: synthetic
base_recipe: params/train/synthetic_r16.yaml
out_dir: runs/paper
rows:
  single: [0]
  linear: [0, 1, 2]
  linear_r16: [0]
  linear_r32: [0]
  r8: [0]
  r16: [0, 1, 2]
  r32: [0]
  r16_no_ga: [0]
  segformer: [0, 1, 2]
test_sets:
  held_out: {dataset: rugd, root: data/sim_test, split: all}     # ganav sim dataset --seed 9000 (docs/training.md)
  shifted: {dataset: rugd, root: data/sim_shift, split: all}     # the same frames with --shift (docs/simulation.md)
