# The shipped checkpoint's stage-1 recipe on training worlds with wide looks (lighting, skies, haze,
# exposure and colours vary more than the standard worlds' and stop short of the shifted held-out
# set's ranges; docs/simulation.md): the common recipe of the paper's comparisons.
# Data: ganav sim dataset --out data/sim_train_wide --n 1600 --seed 1000 --width 640 --height 480 --looks wide
#       ganav sim dataset --out data/sim_val --n 160 --seed 5000 --width 640 --height 480
# (evaluation seeds 9000+ are never used here). Validation is on standard looks.
name: synthetic_r16_wide_looks
model: {variant: ganav-r16, backbone: mit-b0}
data:
  dataset: rugd
  root: data/sim_train_wide
  train_split: all
  val_split: all
  val_root: data/sim_val
  val_max_images: 80
  grouping: rugd_6_sim
  workers: 1
  transform:
    image_scale_wh: [320, 240]
    ratio_range: [0.5, 2.0]
    crop_size_hw: [192, 256]
    cat_max_ratio: 0.75
    test_scale_wh: [320, 240]
# The gradient's norm is clipped at 35: from random weights, GA-Nav-r16's seed 1 drew a first gradient
# of norm 3.3e7 (nearly all of it on the patch embedding's bias), which the momentum carried into a bias
# of 2e5 that no later step undid; the run predicted one class. Healthy steps stay below ~15 after the
# first few (the log's grad_norm_max).
optim: {lr: 0.02, momentum: 0.9, weight_decay: 0.0005, power: 0.9, min_lr: 0.0001, warmup_iters: 100,
        grad_clip_norm: 35.0}
loss: {main_weight: 1.0, aux_weight: 0.4, ga_weight: 1.0}
iterations: 2000
batch_size: 8
val_interval: 500
checkpoint_interval: 100
log_interval: 10
threads: 1
input_size: [240, 320]
half_checkpoint: true
