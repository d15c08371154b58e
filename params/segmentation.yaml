# segmentation_node parameters (ROS parameter-file form). Pass with
#   segmentation_node --ros-args --params-file params/segmentation.yaml
# Empty strings mean "default": checkpoint "" = the shipped one. A parameter left commented out takes its
# default; it is not set to "" here because a later parameter file cannot give a parameter another type
# (ROS keeps the first file's type and drops the later value), so `input_size: [240, 320]` in your own file
# would be ignored.
/**/segmentation_node:
  ros__parameters:
    checkpoint: ""                 # a GA-Nav checkpoint (.pt); "" = ganav_core/weights/ganav_r16_synthetic.pt
    backend: onnxruntime           # torch | onnxruntime (the ONNX graph is exported once and cached)
    device: cpu                    # cpu | cuda (torch fp16 on CUDA)
    # input_size: [240, 320]       # network input [H, W]; unset = the checkpoint's (shipped: 480 x 640, the
                                   # camera's own size); [240, 320] is ~4x faster at 83.5 held-out mIoU, not 88.6
    threads: 2                     # intra-op threads
    spin_wait: false               # onnxruntime's idle threads busy-wait (true only with cores to spare:
                                   # spinning takes the cycles the costmap and planner need)
    precision: fp32                # fp32 | int8 (onnxruntime: convolutions in int8, 1.2x the frames/s at 480 x 640
                                   # for -0.07 held-out mIoU; the graph is built once, about half a minute)
    calibration: ""                # int8 ranges from this folder of camera images; "" = synthetic frames
    image_topic: camera/image_raw
    compressed: false              # true: subscribe <image_topic>/compressed (JPEG or PNG)
    groups_topic: ganav/groups
    overlay_topic: ganav/overlay
    overlay_rate: 2.0              # Hz; 0 disables the overlay
    overlay_alpha: 0.5
    queue_depth: 1                 # sensor QoS depth: the newest frame wins
    diagnostics_rate: 1.0          # Hz
    stats_window: 200              # last N samples behind each /diagnostics latency and rate
    stale_after: 2.0               # s without an image -> STALE on /diagnostics
