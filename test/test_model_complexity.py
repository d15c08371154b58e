"""Complexity counts: the mmcv-style module count on hand-computed cases, and the attention cost
against its closed form."""
import math

import pytest
import torch
from torch import nn

from ganav_core.model import build_model
from ganav_core.model.complexity import count_complexity, module_macs


def test_module_counts_follow_mmcv_rules():
    conv = nn.Conv2d(4, 6, 3, padding=1)
    x = torch.zeros(2, 4, 5, 7)
    total, kernel = module_macs(conv, (x,), conv(x))
    # 3*3*4 MACs per output element and channel, plus one bias add per output element.
    assert kernel == 3 * 3 * 4 * 6 * (2 * 5 * 7) and total == kernel + 6 * 2 * 5 * 7
    dw = nn.Conv2d(6, 6, 3, padding=1, groups=6, bias=False)
    y = torch.zeros(1, 6, 4, 4)
    assert module_macs(dw, (y,), dw(y)) == (9 * 6 * 16, 9 * 6 * 16)
    lin = nn.Linear(8, 3)
    z = torch.zeros(5, 10, 8)
    assert module_macs(lin, (z,), lin(z)) == (5 * 10 * 8 * 3, 5 * 10 * 8 * 3)
    ln = nn.LayerNorm(8)
    assert module_macs(ln, (z,), ln(z)) == (2 * z.numel(), 0)
    relu = nn.ReLU()
    assert module_macs(relu, (z,), relu(z)) == (z.numel(), 0)
    assert module_macs(nn.GELU(), (z,), z) == (0, 0)  # mmcv does not count GELU


def _stage_sizes(h, w):
    sizes = []
    for k, s in [(7, 4), (3, 2), (3, 2), (3, 2)]:
        h, w = (h + 2 * (k // 2) - k) // s + 1, (w + 2 * (k // 2) - k) // s + 1
        sizes.append((h, w))
    return sizes


def _backbone_attention_macs(h, w):
    dims, sr = (32, 64, 160, 256), (8, 4, 2, 1)
    total = 0
    for (sh, sw), c, r in zip(_stage_sizes(h, w), dims, sr):
        n = sh * sw
        n_kv = ((sh - r) // r + 1) * ((sw - r) // r + 1) if r > 1 else n
        total += 2 * (2 * n * n_kv * c)  # q.k and attention x v, two blocks per stage
    return total


@pytest.mark.parametrize("variant,stage", [("ganav-r8", 1), ("ganav-r32", 3)])
def test_attention_macs_match_the_closed_form(variant, stage):
    h, w = 96, 128
    result = count_complexity(build_model(variant=variant), h, w, variant)
    fh, fw = _stage_sizes(h, w)[stage]
    n = fh * fw
    ga = 2 * n * n * 384 + n * (fh + fw) * 384  # q.k, attention x v, relative logits per axis
    expected = (_backbone_attention_macs(h, w) + ga) / 1e9
    assert math.isclose(result.gmacs_attention, expected, rel_tol=1e-6)
    assert math.isclose(result.gflops_total, 2 * (result.gmacs_modules + result.gmacs_attention))


def test_segformer_attention_is_the_backbone_alone():
    result = count_complexity(build_model(variant="segformer-b0"), 64, 64, "segformer-b0")
    assert math.isclose(result.gmacs_attention, _backbone_attention_macs(64, 64) / 1e9, rel_tol=1e-6)


def test_ganav_r8_module_gmacs_are_within_10_percent_of_the_paper():
    result = count_complexity(build_model(variant="ganav-r8"), 550, 688, "ganav-r8")
    assert abs(result.gmacs_modules - 18.69) / 18.69 < 0.10
    assert result.params == build_model(variant="ganav-r8").inference_parameters()
    assert result.params_with_aux > result.params
