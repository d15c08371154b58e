"""The metrics log (JSON lines) and a PNG plot of the training curves."""
from __future__ import annotations

import json
from pathlib import Path


class MetricsLog:
    """Appends one JSON object per line; a resumed run keeps appending to the same file."""

    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)

    def write(self, record: dict) -> None:
        with self.path.open("a") as f:
            f.write(json.dumps(record, allow_nan=False, default=float) + "\n")

    def read(self) -> list[dict]:
        if not self.path.exists():
            return []
        return [json.loads(line) for line in self.path.read_text().splitlines() if line.strip()]


def plot_curves(records: list[dict], path: Path, title: str = "") -> Path:
    """Loss parts and lr against iteration, and validation mIoU when present."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    train = [r for r in records if r.get("kind") == "train"]
    val = [r for r in records if r.get("kind") == "val"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    if train:
        its = [r["iter"] for r in train]
        for key in sorted({k for r in train for k in r.get("loss_parts", {})}):
            axes[0].plot(its, [r["loss_parts"].get(key, float("nan")) for r in train], label=key)
        axes[0].plot(its, [r["loss"] for r in train], label="total", color="black")
        axes[0].set_yscale("log")
        axes[0].legend()
        axes[1].plot(its, [r["lr"] for r in train])
    axes[0].set_title("loss")
    axes[1].set_title("learning rate")
    if val:
        axes[2].plot([r["iter"] for r in val], [r["mIoU"] for r in val], marker="o")
    axes[2].set_title("validation mIoU (%)")
    for ax in axes:
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
