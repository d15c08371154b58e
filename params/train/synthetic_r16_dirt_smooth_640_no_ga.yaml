# The GA ablation of the shipped checkpoint's stage 3: synthetic_r16_dirt_smooth_640.yaml with the
# GA loss off (same start, data, schedule and iterations). Stage 2's own ablation is
# synthetic_r16_dirt_smooth_no_ga.yaml, stage 1's synthetic_r16_no_ga.yaml.
name: synthetic_r16_dirt_smooth_640_no_ga
model: {variant: ganav-r16, backbone: mit-b0}
init_checkpoint: runs/synthetic_r16_dirt_smooth/final.pt
data:
  dataset: rugd
  root: data/sim_train
  train_split: all
  val_split: all
  val_root: data/sim_val
  val_max_images: 80
  grouping: rugd_6_sim_dirt_smooth
  workers: 1
  transform:
    image_scale_wh: [480, 360]
    ratio_range: [0.5, 2.0]
    crop_size_hw: [192, 256]
    cat_max_ratio: 0.75
    test_scale_wh: [640, 480]
optim: {lr: 0.005, momentum: 0.9, weight_decay: 0.0005, power: 0.9, min_lr: 0.0001, warmup_iters: 50}
loss: {main_weight: 1.0, aux_weight: 0.4, ga_weight: 0.0}
iterations: 1500
batch_size: 8
val_interval: 500
checkpoint_interval: 100
log_interval: 10
threads: 2
input_size: [480, 640]
half_checkpoint: true
