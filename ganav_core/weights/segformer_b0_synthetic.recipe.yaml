# The shipped SegFormer-B0 checkpoint, stage 3: SegFormer-B0 (MiT-B0 encoder, all-MLP decoder, no
# pretrained encoder) trained exactly like the shipped GA-Nav-r16 (ganav_r16_synthetic.recipe.yaml):
# the same three stages, data, grouping, crops, schedules and iterations, only the network changed.
# Stage 1 is params/paper/synthetic_standard_looks.yaml's segformer row (the shipped recipe's stage 1,
# 2000 iterations, grouping rugd_6_sim), stage 2 params/train/synthetic_segformer_dirt_smooth.yaml
# (2000 iterations, grouping rugd_6_sim_dirt_smooth), stage 3 this recipe (1500 iterations at the
# camera's 640 x 480 scale). It is the navigation benchmark's SegFormer-B0 + elevation row.
name: synthetic_segformer_dirt_smooth_640
model: {variant: segformer-b0, backbone: mit-b0}
init_checkpoint: runs/synthetic_segformer_dirt_smooth/final.pt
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
loss: {main_weight: 1.0, aux_weight: 0.4, ga_weight: 1.0}
iterations: 1500
batch_size: 8
val_interval: 500
checkpoint_interval: 100
log_interval: 10
threads: 2
input_size: [480, 640]
half_checkpoint: true
