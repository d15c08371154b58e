# SegFormer-B0 trained exactly like the shipped GA-Nav checkpoint, stage 2 (synthetic_r16_dirt_smooth.yaml
# with the network changed). Stage 1 is the standard-looks comparison plan's segformer row
# (`ganav bench paper train --plan params/paper/synthetic_standard_looks.yaml --rows segformer`:
# synthetic_r16.yaml with segformer-b0, seed 0). Data: as synthetic_r16.yaml.
name: synthetic_segformer_dirt_smooth
model: {variant: segformer-b0, backbone: mit-b0}
init_checkpoint: runs/paper_standard_looks/segformer_seed0/final.pt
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
    image_scale_wh: [320, 240]
    ratio_range: [0.5, 2.0]
    crop_size_hw: [192, 256]
    cat_max_ratio: 0.75
    test_scale_wh: [320, 240]
optim: {lr: 0.01, momentum: 0.9, weight_decay: 0.0005, power: 0.9, min_lr: 0.0001, warmup_iters: 50}
loss: {main_weight: 1.0, aux_weight: 0.4, ga_weight: 1.0}
iterations: 2000
batch_size: 8
val_interval: 500
checkpoint_interval: 100
log_interval: 10
threads: 2
input_size: [240, 320]
half_checkpoint: true
