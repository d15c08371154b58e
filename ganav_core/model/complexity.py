"""Parameter and multiply-add counts, the way the paper's tooling (mmcv's flops counter) counts them.

mmcv counts modules only: Conv (kernel MACs + bias), Linear (input elements x out features), norm layers
(elements, x2 with affine terms), ReLU-type activations and Upsample (output elements). Functional ops,
attention matmuls included, are not counted; the paper calls the result "GFLOPs". `count_complexity`
also measures every matmul/conv with torch's FlopCounterMode, so the attention cost shows separately.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from .blocks import plain_resizes

_NORMS = (nn.BatchNorm1d, nn.BatchNorm2d, nn.LayerNorm, nn.GroupNorm, nn.InstanceNorm2d)
_ACTIVATIONS = (nn.ReLU, nn.ReLU6, nn.LeakyReLU, nn.PReLU, nn.ELU)


def module_macs(module: nn.Module, inputs: tuple, output) -> tuple[int, int]:
    """mmcv's count for one call of a leaf module, and the part of it that is matmul/conv kernel work
    (what FlopCounterMode also sees). (0, 0) for modules mmcv does not count."""
    x = inputs[0]
    if isinstance(module, nn.Conv2d):
        out_elems = output.shape[0] * output.shape[2] * output.shape[3]
        per_position = module.kernel_size[0] * module.kernel_size[1] * module.in_channels // module.groups
        macs = per_position * module.out_channels * out_elems
        return macs + (module.out_channels * out_elems if module.bias is not None else 0), macs
    if isinstance(module, nn.Linear):
        macs = x.numel() * module.out_features
        return macs, macs
    if isinstance(module, _NORMS):
        affine = getattr(module, "affine", getattr(module, "elementwise_affine", False))
        return x.numel() * (2 if affine else 1), 0
    if isinstance(module, _ACTIVATIONS + (nn.Upsample,)):
        return output.numel(), 0
    return 0, 0


@dataclass(frozen=True)
class Complexity:
    variant: str
    height: int
    width: int
    params: int  # inference parameters (auxiliary heads excluded)
    params_with_aux: int
    gmacs_modules: float  # the paper's "GFLOPs": mmcv-style module count
    gmacs_attention: float  # matmuls outside modules (attention), measured by FlopCounterMode
    gmacs_total: float  # modules + attention
    gflops_total: float  # 2 x multiply-adds, attention included

    def as_dict(self) -> dict:
        return asdict(self)


def count_complexity(model: nn.Module, height: int, width: int, variant: str = "") -> Complexity:
    """Count one batch-1 inference at height x width (the model is put in eval mode)."""
    model.eval()
    counted = [0, 0]  # mmcv-style total, its matmul/conv kernel part

    def hook(m, i, o):
        total, kernel = module_macs(m, i, o)
        counted[0] += total
        counted[1] += kernel

    hooks = [m.register_forward_hook(hook) for m in model.modules() if not list(m.children())]
    x = torch.zeros(1, 3, height, width)
    try:
        # plain_resizes: count the network as defined (and as the paper's tooling sees it), not the
        # inference shortcut that runs the per-stage convs only where a shrinking resize reads.
        with torch.no_grad(), FlopCounterMode(display=False) as counter, plain_resizes(), \
                torch.nn.attention.sdpa_kernel(torch.nn.attention.SDPBackend.MATH):
            model(x)
    finally:
        for h in hooks:
            h.remove()
    # FlopCounterMode sees every matmul/conv at 2 FLOPs per multiply-add; what the modules do not
    # account for is the functional attention (q.k, attention x v, relative position logits).
    measured_macs = counter.get_total_flops() / 2
    params_all = sum(p.numel() for p in model.parameters())
    params = model.inference_parameters() if hasattr(model, "inference_parameters") else params_all
    gm = counted[0] / 1e9
    ga = max(measured_macs - counted[1], 0) / 1e9
    return Complexity(variant, height, width, params, params_all, gm, ga, gm + ga, 2 * (gm + ga))
