"""Semantic + elevation cost, the paper's element-wise sum, in OccupancyGrid semantics."""
from __future__ import annotations

import numpy as np

from ..grid import LETHAL, UNKNOWN


def fuse(semantic: np.ndarray, elevation: np.ndarray) -> np.ndarray:
    """int8 fused cost: the sum where both layers know the cell, the known one where one does,
    unknown (-1) where neither does. A lethal layer makes the cell lethal; a sum of two non-lethal
    costs stops at 99, so lethal always means some layer judged the cell impassable."""
    sem = semantic.astype(np.int16)
    elev = elevation.astype(np.int16)
    sem_known, elev_known = sem >= 0, elev >= 0
    total = np.minimum(np.where(sem_known, sem, 0) + np.where(elev_known, elev, 0), LETHAL - 1)
    lethal = (sem == LETHAL) | (elev == LETHAL)
    out = np.where(lethal, LETHAL, total)
    return np.where(sem_known | elev_known, out, UNKNOWN).astype(np.int8)
