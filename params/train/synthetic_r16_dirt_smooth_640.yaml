# The shipped checkpoint, stage 3: stage 2 (synthetic_r16_dirt_smooth.yaml) fine-tuned at a larger
# image scale so the network's input can be the camera's native 640 x 480. Stage 2 trained on
# images rescaled around 320 x 240 (x0.5-2) and scores 82.2 mIoU at 240 x 320 input but 85.7 at
# 480 x 640 (finer output stride on the same pixels); this stage centres the rescale on 480 x 360
# (x0.5-2: 240 x 180 to 960 x 720), so both input sizes lie inside the training range. Same crop,
# so the same cost per iteration. Data and grouping as stage 2 (seeds 1000+ train, 5000+
# validation; evaluation seeds 9000+).
name: synthetic_r16_dirt_smooth_640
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
loss: {main_weight: 1.0, aux_weight: 0.4, ga_weight: 1.0}
iterations: 1500
batch_size: 8
val_interval: 500
checkpoint_interval: 100
log_interval: 10
threads: 2
input_size: [480, 640]
half_checkpoint: true
