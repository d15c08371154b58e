"""Datasets (RUGD, RELLIS-3D, a folder of the user's own data), splits, transforms and loaders."""
from .base import Frame, RawSample, SegmentationDataset, resolve_grouping  # noqa: F401
from .folder import FolderDataset
from .labels import ColourTable, read_colour_label, read_id_label, read_image  # noqa: F401
from .loader import SeededSampler, make_loader, seed_worker  # noqa: F401
from .rellis import RellisDataset
from .rugd import RUGD_COLOURS, RugdDataset, rugd_class_ids  # noqa: F401
from .splits import RUGD_OFFICIAL_SPLITS, FrameRef, read_split_file  # noqa: F401
from .transforms import (  # noqa: F401
    MEAN_RGB,
    STD_RGB,
    EvalTransform,
    NormalizeOnly,
    TrainTransform,
    TransformConfig,
    rescale_size,
    to_tensor,
)

DATASETS = {"rugd": RugdDataset, "rellis": RellisDataset, "folder": FolderDataset}
DEFAULT_GROUPING = {"rugd": "rugd_6", "rellis": "rellis_6"}


def open_dataset(kind: str, root, split: str, grouping=None, transform=None) -> SegmentationDataset:
    """The dataset `kind` (rugd | rellis | folder) at `root`; a folder dataset brings its own grouping."""
    from ..errors import GanavError

    if kind not in DATASETS:
        raise GanavError(f"dataset must be one of {', '.join(DATASETS)}, got {kind!r}")
    if kind == "folder":
        if grouping is not None:
            raise GanavError("a folder dataset defines its grouping in its dataset.yaml; do not pass one")
        return FolderDataset(root, split, transform)
    return DATASETS[kind](root, split, grouping or DEFAULT_GROUPING[kind], transform)
