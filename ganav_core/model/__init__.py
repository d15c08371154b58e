"""GA-Nav networks: MiT backbone, GA head, baselines, losses and the factory."""
from .config import VARIANTS, ModelConfig  # noqa: F401
from .losses import LossConfig, combined_loss, ga_loss, segmentation_ce  # noqa: F401
from .segmentor import Segmentor, TrainOutput, build_model, check_image_tensor  # noqa: F401
