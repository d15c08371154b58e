"""Oracle tests: our MiT-B0 and segformer-b0 against HuggingFace transformers' SegFormer."""
import pytest
import torch

transformers = pytest.importorskip("transformers")
from transformers import SegformerConfig, SegformerForSemanticSegmentation, SegformerModel  # noqa: E402

from ganav_core.model import build_model  # noqa: E402
from ganav_core.model.mit import MIT_SPECS, MixTransformer  # noqa: E402
from ganav_core.model.weights import load_encoder_weights, load_hf_segformer  # noqa: E402

# HuggingFace builds every LayerNorm with PyTorch's default eps.
HF_EPS = 1e-5


def _hf_config(num_labels=6):
    return SegformerConfig(num_labels=num_labels, hidden_dropout_prob=0.0, attention_probs_dropout_prob=0.0,
                           classifier_dropout_prob=0.0, drop_path_rate=0.0)


def _randomise_norms(module):
    # Fresh LayerNorms/BatchNorms are identities; random affine terms make the comparison meaningful.
    gen = torch.Generator().manual_seed(3)
    with torch.no_grad():
        for m in module.modules():
            if isinstance(m, (torch.nn.LayerNorm, torch.nn.BatchNorm2d)):
                m.weight.copy_(1 + 0.2 * torch.randn(m.weight.shape, generator=gen))
                m.bias.copy_(0.2 * torch.randn(m.bias.shape, generator=gen))
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.copy_(0.1 * torch.randn(m.running_mean.shape, generator=gen))
                m.running_var.copy_(1 + 0.3 * torch.rand(m.running_var.shape, generator=gen))


@pytest.fixture(scope="module")
def hf_encoder():
    torch.manual_seed(0)
    model = SegformerModel(_hf_config()).eval()
    _randomise_norms(model)
    return model


@pytest.mark.parametrize("size", [(64, 96), (75, 61)])
def test_mit_b0_stage_outputs_match_transformers(hf_encoder, size):
    ours = MixTransformer(MIT_SPECS["mit-b0"], layer_norm_eps=HF_EPS).eval()
    naming = load_encoder_weights(ours, hf_encoder.state_dict())
    assert naming == "hf5"
    x = torch.randn(2, 3, *size)
    with torch.no_grad():
        theirs = hf_encoder(x, output_hidden_states=True).hidden_states
        mine = ours(x)
    assert len(mine) == 4
    for a, b in zip(mine, theirs):
        assert a.shape == b.shape
        assert (a - b).abs().max().item() < 1e-4


def test_mit_b0_parameter_count_is_the_published_one():
    assert sum(p.numel() for p in MixTransformer(MIT_SPECS["mit-b0"]).parameters()) == 3_319_392


def test_transformers4_names_load_to_the_same_weights(hf_encoder, tmp_path):
    # save_pretrained writes the legacy (transformers 4) key names that published checkpoints carry.
    hf_encoder.save_pretrained(tmp_path)
    from safetensors.torch import load_file

    legacy = load_file(str(tmp_path / "model.safetensors"))
    assert any(k.startswith("encoder.block.0.0.") for k in legacy)
    ours = MixTransformer(MIT_SPECS["mit-b0"], layer_norm_eps=HF_EPS).eval()
    assert load_encoder_weights(ours, tmp_path / "model.safetensors") == "hf4"
    x = torch.randn(1, 3, 64, 64)
    with torch.no_grad():
        expected = hf_encoder(x, output_hidden_states=True).hidden_states[-1]
        assert (ours(x)[-1] - expected).abs().max().item() < 1e-4


def test_segformer_b0_logits_match_transformers():
    torch.manual_seed(1)
    hf = SegformerForSemanticSegmentation(_hf_config()).eval()
    _randomise_norms(hf)
    ours = build_model(variant="segformer-b0", layer_norm_eps=HF_EPS, aux_heads=False).eval()
    load_hf_segformer(ours, hf.state_dict())
    x = torch.randn(2, 3, 96, 128)
    with torch.no_grad():
        theirs = torch.nn.functional.interpolate(hf(x).logits, size=x.shape[-2:], mode="bilinear",
                                                 align_corners=False)
        mine = ours(x)
    assert mine.shape == (2, 6, 96, 128)
    assert (mine - theirs).abs().max().item() < 1e-4
