"""GA head: shapes from the GA-Nav paper and its reference code, relative-position attention against
a by-definition implementation, any input size, the training-only diagonal branch, and the GA loss."""
import math

import pytest
import torch

from ganav_core.errors import GanavError
from ganav_core.model import ModelConfig, build_model, ga_loss
from ganav_core.model.ga_head import GAHead, GroupAttention, LinearFusionHead, MultiScaleFusion


def _convs(module):
    return [m for m in module.modules() if isinstance(m, torch.nn.Conv2d)]


@pytest.mark.parametrize("variant,stage", [("ganav-r8", 1), ("ganav-r16", 2), ("ganav-r32", 3)])
def test_ga_head_layers_follow_the_reference(variant, stage):
    head = build_model(variant=variant).decode_head
    assert isinstance(head, GAHead) and head.bottleneck_stage == stage
    # 1. one 1x1 conv per stage C_i -> 384 (BN follows, so no bias)
    assert [(c.in_channels, c.out_channels, c.kernel_size, c.bias is None)
            for c in (s[0] for s in head.stage_convs)] == [(32, 384, (1, 1), True), (64, 384, (1, 1), True),
                                                           (160, 384, (1, 1), True), (256, 384, (1, 1), True)]
    # 2. fusion 1536 -> 384
    assert (head.fuse[0].in_channels, head.fuse[0].out_channels, head.fuse[0].kernel_size) == (1536, 384, (1, 1))
    # 3. attention: 6 heads of 64 channels, q/k/v 1x1 convs without bias, scale 64^-0.5
    att = head.attention
    assert (att.heads, att.head_dim) == (6, 64) and math.isclose(att.scale, 64 ** -0.5)
    for conv in (att.q, att.k, att.v):
        assert (conv.in_channels, conv.out_channels, conv.kernel_size, conv.bias) == (384, 384, (1, 1), None)
    assert att.rel_h.shape == (2 * att.max_tokens - 1, 64) == att.rel_w.shape
    assert not any(isinstance(m, torch.nn.Linear) for m in head.modules())  # NCHW convs only
    # 4. 384 -> 64 then concat (448) -> 3x3 conv -> 384
    assert (head.attention_proj[0].in_channels, head.attention_proj[0].out_channels) == (384, 64)
    assert (head.merge[0].in_channels, head.merge[0].out_channels, head.merge[0].kernel_size) == (448, 384, (3, 3))
    # 5. Dropout2d 0.1 and the 384 -> G classifier
    assert isinstance(head.dropout, torch.nn.Dropout2d) and head.dropout.p == 0.1
    assert (head.classifier.in_channels, head.classifier.out_channels) == (384, 6)


def test_attention_heads_follow_the_grouping():
    head = build_model(variant="ganav-r16", num_classes=4).decode_head
    assert (head.attention.heads, head.attention.head_dim, head.classifier.out_channels) == (4, 96, 4)


def _attention_by_definition(att, x):
    """logits[g, i, j] = q_i . (k_j + R_h[y_j - y_i] + R_w[x_j - x_i]) with q scaled, loop over tokens."""
    _b, c, h, w = x.shape
    g, d = att.heads, att.head_dim
    q = att.q(x)[0].view(g, d, h * w) * att.scale
    k = att.k(x)[0].view(g, d, h * w)
    v = att.v(x)[0].view(g, d, h * w)
    centre = att.max_tokens - 1
    logits = torch.zeros(g, h * w, h * w)
    for i in range(h * w):
        yi, xi = divmod(i, w)
        for j in range(h * w):
            yj, xj = divmod(j, w)
            key = k[:, :, j] + att.rel_h[yj - yi + centre] + att.rel_w[xj - xi + centre]
            logits[:, i, j] = (q[:, :, i] * key).sum(-1)
    out = torch.einsum("gij,gdj->gdi", logits.softmax(-1), v).reshape(1, c, h, w)
    return out, torch.diagonal(logits, dim1=1, dim2=2).reshape(1, g, h, w)


@pytest.mark.parametrize("grid", [(3, 4), (5, 2)])
def test_relative_position_attention_matches_its_definition(grid):
    torch.manual_seed(0)
    att = GroupAttention(channels=24, heads=3, max_tokens_per_axis=6).eval()
    x = torch.randn(1, 24, *grid)
    with torch.no_grad():
        out, diagonal = att(x, with_diagonal=True)
        expected_out, expected_diag = _attention_by_definition(att, x)
    assert torch.allclose(out, expected_out, atol=1e-5)
    assert torch.allclose(diagonal, expected_diag, atol=1e-5)


def test_relative_tables_reject_grids_beyond_the_documented_maximum():
    att = GroupAttention(channels=12, heads=3, max_tokens_per_axis=4)
    with pytest.raises(GanavError, match="max_tokens_per_axis=4"):
        att(torch.randn(1, 12, 5, 3))


def test_same_weights_run_at_any_input_size():
    torch.manual_seed(0)
    model = build_model(variant="ganav-r8").eval()
    with torch.no_grad():
        for h, w in [(300, 375), (480, 640), (550, 688)]:
            logits = model(torch.randn(1, 3, h, w))
            assert logits.shape == (1, 6, h, w)
            assert torch.isfinite(logits).all()


def test_training_returns_diagonals_and_inference_skips_them(monkeypatch):
    model = build_model(variant="ganav-r32")
    model.train()
    out = model(torch.randn(2, 3, 64, 96))
    assert out.logits.shape == (2, 6, 64, 96)
    assert out.attention_diagonal.shape == (2, 6, 2, 3)  # the 1/32 grid
    assert [a.shape for a in out.aux_logits] == [(2, 6, 4, 6), (2, 6, 8, 12)]  # 1/16 and 1/8 stages
    # Inference must not even compute the diagonal.
    calls = []
    original = GroupAttention.forward

    def spy(self, x, with_diagonal=False):
        calls.append(with_diagonal)
        return original(self, x, with_diagonal)

    monkeypatch.setattr(GroupAttention, "forward", spy)
    model.eval()
    with torch.no_grad():
        assert isinstance(model(torch.randn(1, 3, 64, 96)), torch.Tensor)
    assert calls == [False]


def test_ga_loss_is_binary_ce_with_logit_2s_minus_1_and_skips_ignore():
    diag = torch.tensor([[[[0.0, 1.0]], [[2.0, -1.0]]]])  # (1, G=2, 1, 2)
    labels = torch.tensor([[[1, 255]]])
    # Only pixel 0 counts: group 0 negative with s=0, group 1 positive with s=2.
    negative, positive = torch.sigmoid(torch.tensor(-1.0)).item(), torch.sigmoid(torch.tensor(3.0)).item()
    expected = -math.log(1 - negative) - math.log(positive)
    assert math.isclose(ga_loss(diag, labels).item(), expected, rel_tol=1e-6)


def test_ga_loss_moves_the_attention_diagonals_toward_the_group_masks():
    torch.manual_seed(0)
    att = GroupAttention(channels=24, heads=3, max_tokens_per_axis=8)
    features = torch.randn(1, 24, 6, 6)
    labels = torch.zeros(1, 24, 24, dtype=torch.long)
    labels[:, :, 8:16] = 1
    labels[:, :, 16:] = 2
    labels[:, :2, :] = 255
    opt = torch.optim.Adam(att.parameters(), lr=1e-2)
    losses = []
    for _ in range(50):
        _, diagonal = att(features, with_diagonal=True)
        loss = ga_loss(diagonal, labels)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] <= 0.5 * losses[0]


def test_a_five_group_grouping_uses_five_heads_of_76_channels():
    model = build_model(variant="ganav-r16", num_classes=5)
    att = model.decode_head.attention
    assert (att.heads, att.head_dim, att.inner_channels, att.q.out_channels) == (5, 76, 380, 380)
    assert model.decode_head.attention_proj[0].in_channels == 380
    model.train()
    out = model(torch.randn(1, 3, 64, 64))
    assert out.logits.shape == (1, 5, 64, 64) and out.attention_diagonal.shape == (1, 5, 4, 4)


def test_more_heads_than_channels_is_rejected():
    from ganav_core.errors import ConfigError

    with pytest.raises(ConfigError, match="cannot hold 12 attention heads"):
        ModelConfig(variant="ganav-r8", num_classes=12, head_channels=8)


def test_the_ga_and_linear_heads_share_one_multi_scale_fusion_under_the_same_names():
    ga = build_model(variant="ganav-r8", aux_heads=False).decode_head
    linear = build_model(variant="ganav-linear", aux_heads=False).decode_head
    assert isinstance(ga, MultiScaleFusion) and isinstance(linear, LinearFusionHead)

    def fusion(head):
        return {k: v for k, v in head.state_dict().items() if k.startswith(("stage_convs.", "fuse."))}

    # Top-level names, as the checkpoints hold them: stage_convs.{i}.{0 conv, 1 BN}, fuse.{0, 1}.
    assert list(fusion(ga)) == list(fusion(linear)) and "stage_convs.3.1.running_mean" in fusion(ga)
    assert "fuse.0.weight" in fusion(ga)
    linear.load_state_dict(fusion(ga), strict=False)
    features = [torch.randn(1, c, 32 // 2 ** i, 48 // 2 ** i) for i, c in enumerate((32, 64, 160, 256))]
    ga.eval()
    linear.eval()
    with torch.no_grad():
        fused = ga.fuse_stages(features)
        assert fused.shape == (1, 384, 16, 24)  # the 1/8 stage of ganav-r8 and ganav-linear
        assert torch.equal(fused, linear.fuse_stages(features))
        assert torch.equal(linear(features)[0], linear.classifier(fused))


def test_single_scale_variant_classifies_the_last_stage_alone():
    model = build_model(variant="ganav-single", aux_heads=False).eval()
    head = model.decode_head
    features = [torch.randn(1, c, 32 // 2 ** i, 48 // 2 ** i) for i, c in enumerate((32, 64, 160, 256))]
    with torch.no_grad():
        logits, diagonal = head(features)
        # Hand-composed: 1x1 conv + BN + ReLU on stage 4, then the classifier; other stages unused.
        expected = head.classifier(head.conv(features[3]))
        altered = [torch.randn_like(f) for f in features[:3]] + [features[3]]
        assert torch.equal(logits, expected) and torch.equal(head(altered)[0], logits)
    assert diagonal is None and logits.shape == (1, 6, 4, 6)
    # 256 x 384 conv (no bias: BN follows) + BN's scale and shift + the 384 x 6 classifier with bias.
    head_params = 256 * 384 + 2 * 384 + 384 * 6 + 6
    assert sum(p.numel() for p in head.parameters()) == head_params
    with torch.no_grad():
        assert model(torch.randn(1, 3, 64, 96)).shape == (1, 6, 64, 96)


@pytest.mark.parametrize("variant, stage_channels", [("ganav-r8", 64), ("ganav-r16", 160), ("ganav-r32", 256)])
def test_attention_projection_can_follow_the_bottleneck_stage_as_the_reference_code(variant, stage_channels):
    ours = build_model(variant=variant, aux_heads=False)
    reference = build_model(variant=variant, aux_heads=False, attention_out_channels=None)
    assert reference.decode_head.attention_proj[0].out_channels == stage_channels
    assert reference.decode_head.merge[0].in_channels == 384 + stage_channels
    # Extra parameters: the projection's weights + BN, and the 3x3 merge conv's wider input.
    extra = (stage_channels - 64) * (384 + 2) + (stage_channels - 64) * 384 * 9
    assert reference.inference_parameters() - ours.inference_parameters() == extra


def test_linear_fusion_runs_at_the_stage_it_is_given_and_only_linear_takes_one():
    from ganav_core.errors import ConfigError

    features = [torch.randn(1, c, 32 // 2 ** i, 48 // 2 ** i) for i, c in enumerate((32, 64, 160, 256))]
    for stage, size in ((1, (16, 24)), (2, (8, 12)), (3, (4, 6))):
        head = build_model(variant="ganav-linear", aux_heads=False, fusion_stage=stage).decode_head.eval()
        with torch.no_grad():
            assert head(features)[0].shape[-2:] == size
    with pytest.raises(ConfigError, match=r"model\.fusion_stage: only ganav-linear"):
        ModelConfig(variant="ganav-r16", fusion_stage=3)
    with pytest.raises(ConfigError, match="fusion_stage"):
        build_model(variant="ganav-linear", fusion_stage=4)  # bounds are checked where configs are loaded
