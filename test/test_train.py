"""Training: schedule, a tiny end-to-end run, exact resume, fine-tuning across groupings, DDP on gloo."""
import json
import math

import pytest
import torch
import torch.multiprocessing as mp
from fixtures import make_rugd_tree

from ganav_core.checkpoint import load_checkpoint
from ganav_core.config import load_config
from ganav_core.errors import ConfigError, GanavError
from ganav_core.train import OptimConfig, TrainConfig, learning_rate, load_train_config, train


def test_poly_schedule_matches_torch_polynomial_lr():
    cfg = OptimConfig(lr=0.01, power=0.9, min_lr=0.0, warmup_iters=0)
    opt = torch.optim.SGD([torch.zeros(1, requires_grad=True)], lr=0.01)
    sched = torch.optim.lr_scheduler.PolynomialLR(opt, total_iters=100, power=0.9)
    for it in range(100):
        assert math.isclose(learning_rate(it, 100, cfg), opt.param_groups[0]["lr"], rel_tol=1e-9)
        opt.step()
        sched.step()


def test_warmup_and_floor_by_hand():
    cfg = OptimConfig(lr=0.01, power=1.0, min_lr=1e-4, warmup_iters=10, warmup_ratio=0.0)
    # iteration 5 of 100: poly (0.01 - 1e-4) * 0.95 + 1e-4, then half of it in warm-up.
    assert math.isclose(learning_rate(5, 100, cfg), ((0.01 - 1e-4) * 0.95 + 1e-4) * 0.5)
    assert math.isclose(learning_rate(100, 100, cfg), 1e-4)


def _tiny(tmp_path, **overrides):
    root = make_rugd_tree(tmp_path / "rugd", frames=4, size=(48, 64))
    doc = {
        "name": "tiny", "out_dir": str(tmp_path / "run"),
        "model": {"variant": "ganav-r32", "dropout": 0.0, "drop_path_rate": 0.0},
        "data": {"dataset": "rugd", "root": str(root), "train_split": "all", "val_split": "all", "workers": 0,
                 "transform": {"image_scale_wh": [64, 48], "ratio_range": [0.9, 1.1], "crop_size_hw": [48, 64],
                               "test_scale_wh": [64, 48]}},
        "optim": {"lr": 0.02, "warmup_iters": 2},
        "iterations": 6, "batch_size": 2, "val_interval": 3, "checkpoint_interval": 2, "log_interval": 1,
        "threads": 1,
    }
    for key, value in overrides.items():
        doc[key] = {**doc[key], **value} if isinstance(value, dict) else value
    return load_config(TrainConfig, doc)


def test_tiny_run_writes_checkpoint_log_and_plot(tmp_path):
    cfg = _tiny(tmp_path, iterations=30, val_interval=15, model={"variant": "ganav-r16"})
    result = train(cfg, progress=False, log=lambda *_: None)
    records = [json.loads(row) for row in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    losses = [r["loss"] for r in records if r["kind"] == "train"]
    assert len(losses) == 30 and sum(losses[-5:]) / 5 < 0.7 * sum(losses[:5]) / 5
    assert {"ce", "aux0", "aux1", "ga"} <= set(records[0]["loss_parts"])
    assert [r["iter"] for r in records if r["kind"] == "val"] == [15, 30]
    assert (tmp_path / "run" / "curves.png").stat().st_size > 1000
    ck = load_checkpoint(result.checkpoint)
    assert ck.meta["grouping"]["name"] == "rugd_6" and ck.meta["input_size"] == [48, 64]
    assert ck.meta["variant"] == "ganav-r16" and ck.meta["metrics"]["mIoU"] == result.validation["mIoU"]
    assert not any(k.startswith("aux_heads.") for k in ck.state_dict)  # inference weights only


def test_resume_continues_exactly(tmp_path, monkeypatch):
    straight = train(_tiny(tmp_path / "a"), progress=False, log=lambda *_: None).model
    cfg = _tiny(tmp_path / "b")
    import ganav_core.train.trainer as trainer

    calls = []
    real_loss = trainer.combined_loss

    def interrupted_at_iteration_5(*args, **kwargs):  # Ctrl-C after latest.pt of iteration 4
        calls.append(1)
        if len(calls) == 5:
            raise KeyboardInterrupt
        return real_loss(*args, **kwargs)

    monkeypatch.setattr(trainer, "combined_loss", interrupted_at_iteration_5)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, progress=False, log=lambda *_: None)
    monkeypatch.setattr(trainer, "combined_loss", real_loss)
    resumed = train(cfg, resume=True, progress=False, log=lambda *_: None).model
    for (name, a), b in zip(straight.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), name
    with pytest.raises(GanavError, match="nothing to resume"):
        train(_tiny(tmp_path / "c"), resume=True, progress=False)


def test_fine_tuning_to_another_grouping_reinitialises_the_classifiers(tmp_path):
    base = train(_tiny(tmp_path / "a", iterations=2), progress=False, log=lambda *_: None).checkpoint
    messages = []
    cfg = _tiny(tmp_path / "b", iterations=1, init_checkpoint=str(base), data={"grouping": "rugd_4"})
    model = train(cfg, progress=False, log=messages.append).model
    note = next(m for m in messages if m.startswith("fine-tuning"))
    assert "re-initialised" in note and "decode_head.classifier" in note and "rugd_4" in note
    assert model.decode_head.classifier.out_channels == 4
    messages.clear()
    train(_tiny(tmp_path / "c", iterations=1, init_checkpoint=str(base)), progress=False, log=messages.append)
    assert any("all weights loaded" in m for m in messages)


def _ddp_worker(rank, cfg, out):
    result = train(cfg, rank=rank, world_size=2, progress=False, log=lambda *_: None)
    torch.save(result.model.state_dict(), out / f"rank{rank}.pt")


def test_two_gloo_processes_hold_the_same_weights(tmp_path, monkeypatch):
    monkeypatch.setenv("MASTER_ADDR", "127.0.0.1")
    monkeypatch.setenv("MASTER_PORT", str(29500 + (hash(str(tmp_path)) % 1000)))
    cfg = _tiny(tmp_path, iterations=3, data={"val_split": None}, model={"dropout": 0.1})
    mp.spawn(_ddp_worker, args=(cfg, tmp_path), nprocs=2, join=True)
    a, b = (torch.load(tmp_path / f"rank{r}.pt", weights_only=True) for r in (0, 1))
    init = load_checkpoint(tmp_path / "run" / "final.pt").state_dict
    # Parameters are all-reduced every step; BatchNorm running statistics are per rank between steps
    # (DDP broadcasts rank 0's buffers at the start of each forward).
    buffers = {k for k in a if "running_" in k or "num_batches_tracked" in k}
    differing = [k for k in a if k not in buffers and not torch.equal(a[k], b[k])]
    assert differing == []
    assert not torch.equal(a["decode_head.classifier.weight"], torch.zeros_like(a["decode_head.classifier.weight"]))
    assert torch.equal(init["decode_head.classifier.weight"], a["decode_head.classifier.weight"])


def test_recipes_load_and_bad_keys_are_named(tmp_path):
    for name in ["rugd_r8", "rugd_r16", "rugd_r32", "rellis_r8", "rellis_r16", "rellis_r32"]:
        cfg = load_train_config(f"params/train/{name}.yaml")
        assert cfg.optim.lr == 0.01 and cfg.iterations == 240_000
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ndata: {root: d, dataset: kitti}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: data\.dataset: 'kitti' is not allowed"):
        load_train_config(bad)
    bad.write_text("name: x\nmodel: {variant: ganav-r16}\n")
    with pytest.raises(ConfigError, match=r"data\.root: required"):
        load_train_config(bad)


def _first_step(tmp_path, monkeypatch, clip):
    """One SGD step (no warm-up, so lr is the base lr): initial weights, updated weights, the log record."""
    import ganav_core.train.trainer as trainer

    initial = {}
    real_build = trainer.build_model

    def build_and_keep(cfg):
        model = real_build(cfg)
        initial.update({k: p.detach().clone() for k, p in model.named_parameters()})
        return model

    monkeypatch.setattr(trainer, "build_model", build_and_keep)
    cfg = _tiny(tmp_path, iterations=1, optim={"warmup_iters": 0, "momentum": 0.0, "grad_clip_norm": clip},
                data={"val_split": None})
    model = train(cfg, progress=False, log=lambda *_: None).model
    record = json.loads((tmp_path / "run" / "metrics.jsonl").read_text().splitlines()[0])
    return initial, dict(model.named_parameters()), record, cfg.optim


def _applied_gradient_norm(initial, updated, optim):
    """||g|| of the gradient SGD applied: w1 = w0 - lr (g + wd w0)."""
    squares = sum(((initial[k] - p.detach()) / optim.lr - optim.weight_decay * initial[k]).double().pow(2).sum()
                  for k, p in updated.items())
    return float(squares) ** 0.5


def test_logged_gradient_norm_is_the_applied_one_and_clipping_caps_it(tmp_path, monkeypatch):
    initial, updated, record, optim = _first_step(tmp_path / "free", monkeypatch, None)
    free_norm = record["grad_norm_max"]
    assert record["clipped_steps"] == 0 and free_norm > 0.5
    assert _applied_gradient_norm(initial, updated, optim) == pytest.approx(free_norm, rel=1e-3)
    cap = free_norm / 4
    initial, updated, record, optim = _first_step(tmp_path / "clipped", monkeypatch, cap)
    assert record["clipped_steps"] == 1 and record["grad_norm_max"] == pytest.approx(free_norm, rel=1e-5)
    assert _applied_gradient_norm(initial, updated, optim) == pytest.approx(cap, rel=1e-3)


def test_half_checkpoint_keeps_what_fp16_cannot_hold_and_refuses_nan(tmp_path):
    from ganav_core.checkpoint import save_checkpoint
    from ganav_core.model import build_model

    model = build_model(variant="ganav-r32", aux_heads=False).eval()
    with torch.no_grad():  # what a run whose patch-embedding bias ran away left (2e5 > fp16's 65504)
        model.backbone.stages[0].patch_embed.proj.bias[0] = 2.0e5
    image = torch.randn(1, 3, 64, 64)
    with torch.no_grad():
        expected = model(image)
    ck = load_checkpoint(save_checkpoint(tmp_path / "half.pt", model, half=True))
    assert ck.state_dict["backbone.stages.0.patch_embed.proj.bias"].dtype == torch.float32
    assert ck.state_dict["decode_head.classifier.weight"].dtype == torch.float16
    with torch.no_grad():
        restored = ck.build()(image)
    assert torch.isfinite(restored).all()
    assert torch.allclose(restored, expected, atol=0.05 * expected.abs().max().item())
    with torch.no_grad():
        model.decode_head.classifier.weight[0, 0] = float("nan")
    with pytest.raises(GanavError, match=r"decode_head\.classifier\.weight holds non-finite"):
        save_checkpoint(tmp_path / "nan.pt", model, half=True)
    assert not (tmp_path / "nan.pt").exists()
