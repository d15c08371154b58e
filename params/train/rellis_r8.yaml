# GA-Nav-r8 on RELLIS-3D, the paper's recipe (Guan et al., RA-L 2022). data.root: your local
# RELLIS-3D (raw Rellis-3D/<seq>/pylon_camera_node... or the flattened image/ + annotation/ layout).
name: rellis_r8
model: {variant: ganav-r8, backbone: mit-b0}
data:
  dataset: rellis
  root: data/RELLIS-3D
  train_split: train
  val_split: val
  grouping: rellis_6
  workers: 4
  transform:
    image_scale_wh: [1920, 1200]
    ratio_range: [0.5, 2.0]
    crop_size_hw: [375, 600]
    cat_max_ratio: 1.0
    test_scale_wh: [600, 375]
optim: {lr: 0.01, momentum: 0.9, weight_decay: 0.0005, power: 0.9, min_lr: 0.0001, warmup_iters: 1500}
loss: {main_weight: 1.0, aux_weight: 0.4, ga_weight: 1.0}
iterations: 240000
batch_size: 2
val_interval: 8000
checkpoint_interval: 8000
input_size: [375, 600]
