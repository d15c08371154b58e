# The paper's comparisons (Guan et al., RA-L 2022) on the synthetic worlds. Every row trains with one
# recipe, the shipped checkpoint's stage 1 on training worlds with wide looks (grouping rugd_6_sim,
# 192 x 256 crops, batch 8, lr 0.02, gradient norm clipped at 35, 2000 iterations, images rescaled
# around 320 x 240; see the recipe for the data commands); only the network, or the GA loss, differs.
# rows: row -> seeds (the row names are fixed: see `ganav bench paper --help`). Three seeds where the
# paper's central claims rest (linear fusion, GA-Nav-r16, SegFormer-B0), one elsewhere.
# About 25-40 minutes per run on one core of a 2-core CPU (r8 longer; two runs side by side): the
# whole plan is ~10 CPU hours, minutes on a GPU. Each scored run's record (recipe, training curve,
# scores) is kept in results_dir, so the table regenerates without the weights.
name: synthetic
base_recipe: params/train/synthetic_r16_wide_looks.yaml
out_dir: runs/paper
results_dir: docs/paper/runs
notes: docs/paper_notes.md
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
