"""Pretrained encoder weights in the published namings load to the same network; bad files are named."""
import pytest
import torch

from ganav_core.errors import GanavError
from ganav_core.model.mit import MIT_SPECS, MixTransformer
from ganav_core.model.weights import detect_naming, load_encoder_weights


@pytest.fixture(scope="module")
def source():
    torch.manual_seed(0)
    model = MixTransformer(MIT_SPECS["mit-b0"]).eval()
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.01 * torch.randn_like(p))  # LayerNorms away from identity
    return model


def _nvlabs_names(model):
    """The NVlabs SegFormer names, written out by hand: patch_embed{s}, block{s}.{j} with fused kv, norm{s}."""
    sd = {}
    for s, stage in enumerate(model.stages, start=1):
        sd[f"patch_embed{s}.proj.weight"] = stage.patch_embed.proj.weight
        sd[f"patch_embed{s}.proj.bias"] = stage.patch_embed.proj.bias
        sd[f"patch_embed{s}.norm.weight"] = stage.patch_embed.norm.weight
        sd[f"patch_embed{s}.norm.bias"] = stage.patch_embed.norm.bias
        for j, blk in enumerate(stage.blocks):
            p = f"block{s}.{j}."
            a = blk.attn
            sd[p + "norm1.weight"], sd[p + "norm1.bias"] = blk.norm1.weight, blk.norm1.bias
            sd[p + "attn.q.weight"], sd[p + "attn.q.bias"] = a.q.weight, a.q.bias
            sd[p + "attn.kv.weight"] = torch.cat([a.k.weight, a.v.weight])
            sd[p + "attn.kv.bias"] = torch.cat([a.k.bias, a.v.bias])
            sd[p + "attn.proj.weight"], sd[p + "attn.proj.bias"] = a.proj.weight, a.proj.bias
            if a.sr_ratio > 1:
                sd[p + "attn.sr.weight"], sd[p + "attn.sr.bias"] = a.sr.weight, a.sr.bias
                sd[p + "attn.norm.weight"], sd[p + "attn.norm.bias"] = a.sr_norm.weight, a.sr_norm.bias
            sd[p + "norm2.weight"], sd[p + "norm2.bias"] = blk.norm2.weight, blk.norm2.bias
            sd[p + "mlp.fc1.weight"], sd[p + "mlp.fc1.bias"] = blk.mlp.fc1.weight, blk.mlp.fc1.bias
            sd[p + "mlp.dwconv.dwconv.weight"] = blk.mlp.dwconv.weight
            sd[p + "mlp.dwconv.dwconv.bias"] = blk.mlp.dwconv.bias
            sd[p + "mlp.fc2.weight"], sd[p + "mlp.fc2.bias"] = blk.mlp.fc2.weight, blk.mlp.fc2.bias
        sd[f"norm{s}.weight"], sd[f"norm{s}.bias"] = stage.norm.weight, stage.norm.bias
    sd["head.weight"] = torch.zeros(1000, 256)  # the ImageNet classifier of mit_b0.pth, ignored
    return {k: v.detach().clone() for k, v in sd.items()}


def _mmseg_names(model):
    """mmsegmentation 1.x MixVisionTransformer names: layers.{i}.{0 embed, 1 blocks, 2 norm}, fused in_proj,
    the Mix-FFN as 1x1 convs (ffn.layers.0 / .1 / .4)."""
    sd = {}
    for i, stage in enumerate(model.stages):
        sd[f"backbone.layers.{i}.0.projection.weight"] = stage.patch_embed.proj.weight
        sd[f"backbone.layers.{i}.0.projection.bias"] = stage.patch_embed.proj.bias
        sd[f"backbone.layers.{i}.0.norm.weight"] = stage.patch_embed.norm.weight
        sd[f"backbone.layers.{i}.0.norm.bias"] = stage.patch_embed.norm.bias
        for j, blk in enumerate(stage.blocks):
            p = f"backbone.layers.{i}.1.{j}."
            a = blk.attn
            sd[p + "norm1.weight"], sd[p + "norm1.bias"] = blk.norm1.weight, blk.norm1.bias
            sd[p + "attn.attn.in_proj_weight"] = torch.cat([a.q.weight, a.k.weight, a.v.weight])
            sd[p + "attn.attn.in_proj_bias"] = torch.cat([a.q.bias, a.k.bias, a.v.bias])
            sd[p + "attn.attn.out_proj.weight"], sd[p + "attn.attn.out_proj.bias"] = a.proj.weight, a.proj.bias
            if a.sr_ratio > 1:
                sd[p + "attn.sr.weight"], sd[p + "attn.sr.bias"] = a.sr.weight, a.sr.bias
                sd[p + "attn.norm.weight"], sd[p + "attn.norm.bias"] = a.sr_norm.weight, a.sr_norm.bias
            sd[p + "norm2.weight"], sd[p + "norm2.bias"] = blk.norm2.weight, blk.norm2.bias
            sd[p + "ffn.layers.0.weight"] = blk.mlp.fc1.weight[:, :, None, None]
            sd[p + "ffn.layers.0.bias"] = blk.mlp.fc1.bias
            sd[p + "ffn.layers.1.weight"], sd[p + "ffn.layers.1.bias"] = blk.mlp.dwconv.weight, blk.mlp.dwconv.bias
            sd[p + "ffn.layers.4.weight"] = blk.mlp.fc2.weight[:, :, None, None]
            sd[p + "ffn.layers.4.bias"] = blk.mlp.fc2.bias
        sd[f"backbone.layers.{i}.2.weight"], sd[f"backbone.layers.{i}.2.bias"] = stage.norm.weight, stage.norm.bias
    return {k: v.detach().clone() for k, v in sd.items()}


@pytest.mark.parametrize("maker,naming,wrap", [(_nvlabs_names, "nvlabs", None), (_mmseg_names, "mmseg", "state_dict")])
def test_published_namings_load_to_the_same_outputs(source, tmp_path, maker, naming, wrap):
    sd = maker(source)
    path = tmp_path / "weights.pth"
    torch.save({wrap: sd} if wrap else sd, path)
    target = MixTransformer(MIT_SPECS["mit-b0"]).eval()
    assert load_encoder_weights(target, path) == naming
    x = torch.randn(1, 3, 70, 90)
    with torch.no_grad():
        for a, b in zip(target(x), source(x)):
            assert torch.equal(a, b)


def test_weights_of_another_size_are_rejected_naming_the_mismatches(source):
    b1 = MixTransformer(MIT_SPECS["mit-b1"]).state_dict()
    mismatch = r"shape mismatches \(stages\.0\.patch_embed\.proj\.weight \(64, 3, 7, 7\) vs \(32, 3, 7, 7\)"
    with pytest.raises(GanavError, match=mismatch):
        load_encoder_weights(MixTransformer(MIT_SPECS["mit-b0"]), b1)


def test_missing_and_unexpected_keys_are_named(source):
    sd = dict(source.state_dict())
    del sd["stages.3.norm.bias"]
    sd["stages.9.extra.weight"] = torch.zeros(1)
    with pytest.raises(GanavError) as err:
        load_encoder_weights(MixTransformer(MIT_SPECS["mit-b0"]), sd)
    assert "missing 1 keys (stages.3.norm.bias)" in str(err.value)
    assert "unexpected 1 keys (stages.9.extra.weight)" in str(err.value)


def test_unknown_naming_and_unreadable_files_are_one_clear_error(tmp_path):
    with pytest.raises(GanavError, match="not MiT encoder weights in a known naming"):
        load_encoder_weights(MixTransformer(MIT_SPECS["mit-b0"]), {"fc.weight": torch.zeros(2)})
    bad = tmp_path / "broken.pth"
    bad.write_bytes(b"not a torch file")
    with pytest.raises(GanavError, match=r"broken\.pth: cannot read weights"):
        load_encoder_weights(MixTransformer(MIT_SPECS["mit-b0"]), bad)
    with pytest.raises(GanavError, match="weights file not found"):
        load_encoder_weights(MixTransformer(MIT_SPECS["mit-b0"]), tmp_path / "absent.pth")


def test_naming_detection():
    assert detect_naming(["encoder.block.0.0.layer_norm_1.weight"]) == "hf4"
    assert detect_naming(["stages.0.blocks.0.layernorm_before.weight"]) == "hf5"
    assert detect_naming(["block1.0.attn.kv.weight"]) == "nvlabs"
    assert detect_naming(["layers.0.1.0.norm1.weight"]) == "mmseg"
    assert detect_naming(["stages.0.blocks.0.norm1.weight"]) == "ganav"
