"""Training: configuration, schedule, loop (DDP, AMP, resume), metrics log and curves."""
from .config import DataConfig, OptimConfig, TrainConfig, load_train_config  # noqa: F401
from .schedule import learning_rate  # noqa: F401
from .trainer import FINAL, LATEST, TrainResult, checkpoint_meta, init_from_checkpoint, train, train_from_env  # noqa: F401
