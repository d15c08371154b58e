# GA-Nav-r32 on RUGD, the paper's recipe (Guan et al., RA-L 2022). Point data.root at your local copy
# of RUGD (RUGD_frames-with-annotations/ and RUGD_annotations/), or pass --root.
name: rugd_r32
model: {variant: ganav-r32, backbone: mit-b0}
data:
  dataset: rugd
  root: data/RUGD
  train_split: train
  val_split: val
  grouping: rugd_6
  workers: 4
  transform:
    image_scale_wh: [688, 550]
    ratio_range: [0.5, 2.0]
    crop_size_hw: [300, 375]
    cat_max_ratio: 0.75
    test_scale_wh: [375, 300]
optim: {lr: 0.01, momentum: 0.9, weight_decay: 0.0005, power: 0.9, min_lr: 0.0001, warmup_iters: 1500}
loss: {main_weight: 1.0, aux_weight: 0.4, ga_weight: 1.0}
iterations: 240000
batch_size: 8
val_interval: 8000
checkpoint_interval: 8000
input_size: [300, 375]
