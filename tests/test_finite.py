"""Finite depth and confidence at every level whatever the sources see: analytic cameras (no overlap, no
baseline, behind the camera), training losses on them, and untrained networks on far-apart real frames."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import instantiate

from mscvp_lit.errors import NonFiniteLossError
from mscvp_lit.geometry.homography import (
    clamp_outside,
    reference_to_source_projection,
    source_pixel_coordinates,
)
from mscvp_lit.models.components.hypotheses import upsample_map
from mscvp_lit.models.module import MVSModule

CONF = Path(__file__).resolve().parents[1] / "conf"
HOLOLENS = Path(__file__).resolve().parents[2] / "shared" / "data" / "hololens_mini"
# the default network and each official-faithful one, with the loss it is trained with
NETS = {"mscvp": "paper", "mscvp_official": "released", "cvp_official": "cvp"}
DMIN, DMAX = 400.0, 800.0
CASES = ["no_overlap", "behind", "identical"]


def _module(name: str) -> MVSModule:
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("main", overrides=[f"model/net={name}", f"model/loss={NETS[name]}"])
    GlobalHydra.instance().clear()
    torch.manual_seed(0)
    return instantiate(cfg.model)


def _source_pose(case: str) -> torch.Tensor:
    """World-to-camera [4, 4] of the source; the reference is the identity."""
    pose = torch.eye(4)
    if case == "no_overlap":  # far to the side, looking the same way: every projection leaves the image
        pose[0, 3] = -1e5
    elif case == "behind":  # turned around: the scene lies behind the source camera
        pose[:3, :3] = torch.diag(torch.tensor([-1.0, 1.0, -1.0]))
    elif case == "partial":  # to the side: the reference's right part leaves the source image
        pose[0, 3] = -300.0
    elif case != "identical":  # "identical": the source is the reference camera (no baseline)
        raise ValueError(case)
    return pose


def _batch(case: str, height: int = 24, width: int = 32, sources: int = 2) -> dict:
    views = sources + 1
    gen = torch.Generator().manual_seed(3)
    k = torch.tensor([[1.2 * width, 0, width / 2], [0, 1.2 * width, height / 2], [0, 0, 1]])
    extrinsics = torch.eye(4).repeat(1, views, 1, 1)
    extrinsics[0, 1:] = _source_pose(case)
    depth = torch.full((1, height, width), 600.0)
    return {
        "images": torch.rand(1, views, 3, height, width, generator=gen),
        "intrinsics": k.expand(1, views, 3, 3).clone(),
        "extrinsics": extrinsics,
        "depth_min": torch.tensor([DMIN], dtype=torch.float64),
        "depth_max": torch.tensor([DMAX], dtype=torch.float64),
        "depth": depth,
        "mask": torch.ones_like(depth, dtype=torch.bool),
        "scan": ["analytic"],
        "view_ids": torch.arange(views).view(1, -1),
    }


def _check_finite(output: dict, unseen: bool) -> None:
    for stage, level in enumerate(output["levels"]):
        for key in ("depth", "hypotheses", "prob", "logits", "auf_confidence", "auf_sigma"):
            if key in level:
                assert torch.isfinite(level[key]).all(), f"level {stage} {key} is not finite"
        assert bool((~level["seen"]).all()) is unseen, f"level {stage}"
    confidence = output["confidence"]
    assert torch.isfinite(output["depth"]).all() and torch.isfinite(confidence).all()
    assert (confidence >= 0).all() and (confidence <= 1 + 1e-6).all()
    assert output["unseen_fraction"].tolist() == [1.0 if unseen else 0.0]


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", list(NETS))
def test_every_level_is_finite_whatever_the_sources_see(name: str, case: str) -> None:
    module = _module(name).eval()
    batch = _batch(case)
    with torch.no_grad():
        output = module.evaluate(batch, num_levels=3)
    unseen = case != "identical"
    _check_finite(output, unseen)
    if unseen and module.net.unseen_pixels == "coarser":
        # nothing to match: the range middle, carried through every finer level, confidence 0
        levels = output["levels"]
        assert torch.equal(levels[0]["depth"], torch.full_like(levels[0]["depth"], (DMIN + DMAX) / 2))
        for coarse, fine in itertools.pairwise(levels):
            assert torch.equal(fine["depth"], upsample_map(coarse["depth"], tuple(fine["depth"].shape[-2:])))
        assert (output["confidence"] == 0).all()


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", list(NETS))
def test_training_loss_and_gradients_stay_finite(name: str, case: str) -> None:
    module = _module(name).train()
    batch = _batch(case)
    output = module(batch)
    _check_finite(output, case != "identical")
    terms = module.loss_fn(output, batch["depth"], batch["mask"])
    assert all(torch.isfinite(v).all() for v in terms.values()), terms
    terms["total"].backward()
    bad = [n for n, p in module.named_parameters() if p.grad is not None and not torch.isfinite(p.grad).all()]
    assert not bad


def test_a_nonfinite_loss_that_slips_through_still_names_the_batch(monkeypatch: pytest.MonkeyPatch) -> None:
    module = _module("mscvp").train()
    batch = _batch("identical")
    forward = type(module.net).forward

    def corrupt(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        output = forward(self, *args, **kwargs)
        for level in output["levels"]:
            level["logits"] = level["logits"] * torch.nan
        return output

    monkeypatch.setattr(type(module.net), "forward", corrupt)
    with pytest.raises(NonFiniteLossError, match=r"analytic/view0.*stop_on_nonfinite_loss=false"):
        module.training_step(batch, 0)


def test_source_coordinates_are_finite_and_park_points_behind_the_camera() -> None:
    k = torch.tensor([[10.0, 0, 4], [0, 10.0, 3], [0, 0, 1]]).view(1, 3, 3)
    src = torch.stack([torch.eye(4), _source_pose("behind")]).unsqueeze(0)
    src[0, 0, 2, 3] = -5.0  # the first source sits on the plane depth 5: a division by zero there
    rot, trans = reference_to_source_projection(k, torch.eye(4).view(1, 4, 4), k.expand(1, 2, 3, 3), src)
    planes = torch.tensor([5.0, 6.0]).view(1, 2, 1, 1)
    xy = source_pixel_coordinates(rot.float(), trans.float(), planes, 6, 8, (0, 6))  # [1, 2, 2, 48, 2]
    assert torch.isfinite(xy).all()
    assert (xy[0, 0, 0] == -3).all() and (xy[0, 1] == -3).all()  # on the source plane; behind the source
    ys, xs = torch.meshgrid(torch.arange(6.0), torch.arange(8.0), indexing="ij")
    # depth 6 is 1 in front of the first source: magnified 6x about the principal point
    expected = torch.stack(((xs.flatten() - 4) * 6 + 4, (ys.flatten() - 3) * 6 + 3), dim=-1)
    assert torch.allclose(xy[0, 0, 1], expected, atol=1e-4)
    clamped = clamp_outside(torch.tensor([[-1e30, 2.5], [math.inf, -0.5], [math.nan, 9.0]]), 6, 8)
    assert torch.equal(clamped[:2], torch.tensor([[-3.0, 2.5], [10.0, -0.5]]))
    assert clamped[2, 0].isnan() and clamped[2, 1] == 8.0


# ------------------------------------------------------------------------------- real frames


def _far_apart_scene(root: Path) -> Path:
    """hololens_mini with each reference's sources 35-44 frames away (symlinks + a new pair.txt)."""
    scene = root / "hololens000"
    (scene / "cams").mkdir(parents=True)
    for name in ("training_list.txt", "validation_list.txt"):
        (root / name).write_text((HOLOLENS / name).read_text())
    for sub in ("blended_images", "rendered_depth_maps"):
        (scene / sub).symlink_to(HOLOLENS / "hololens000" / sub)
    cameras = sorted((HOLOLENS / "hololens000" / "cams").glob("*_cam.txt"))
    for cam in cameras:
        (scene / "cams" / cam.name).symlink_to(cam)
    count = len(cameras)
    lines = [str(count)]
    for ref in range(count):
        sources = [(ref + 35 + k) % count for k in range(10)]
        lines += [str(ref), f"{len(sources)} " + " ".join(f"{s} 1.0" for s in sources)]
    (scene / "cams" / "pair.txt").write_text("\n".join(lines) + "\n")
    return root


@pytest.mark.slow
@pytest.mark.skipif(not HOLOLENS.is_dir(), reason="../shared/data/hololens_mini is absent")
@pytest.mark.parametrize("name", list(NETS))
def test_far_apart_real_frames_give_finite_depth(tmp_path: Path, name: str) -> None:
    from mscvp_lit.data import BlendedMVSDataModule

    dm = BlendedMVSDataModule(
        root=_far_apart_scene(tmp_path), test_views=4, test_resize=[128, 192], validate="quick"
    )
    dm.setup("test")
    dataset = dm.test_dataset
    module = _module(name).eval()
    # the references whose untrained mscvp depth was 100 % NaN before the guards, and a few others
    wanted = {4, 13, 25, 33, 70, 0, 40}
    fractions = []
    for index in range(len(dataset)):
        item = dataset[index]
        if int(item["view_ids"][0]) not in wanted:
            continue
        batch = {k: (v.unsqueeze(0) if torch.is_tensor(v) else [v]) for k, v in item.items()}
        with torch.no_grad():
            output = module.evaluate(batch, num_levels=3)
        for stage, level in enumerate(output["levels"]):
            assert torch.isfinite(level["depth"]).all(), f"view {int(item['view_ids'][0])} level {stage}"
        assert torch.isfinite(output["confidence"]).all()
        unseen = float(output["unseen_fraction"])
        if module.net.unseen_pixels == "coarser":
            assert (output["confidence"] == 0).float().mean() >= unseen - 1e-6
        fractions.append(unseen)
    assert len(fractions) == len(wanted)
    assert max(fractions) > 0.5 and all(0 <= f <= 1 and math.isfinite(f) for f in fractions)


def test_the_test_loop_logs_the_mean_unseen_fraction() -> None:
    import lightning as L
    from torch.utils.data import DataLoader

    items = [{k: v[0] for k, v in _batch(case).items()} for case in CASES]
    trainer = L.Trainer(
        accelerator="cpu", logger=False, enable_progress_bar=False, enable_model_summary=False
    )
    trainer.test(_module("mscvp"), DataLoader(items, batch_size=1))  # type: ignore[arg-type]
    # no_overlap and behind: 1 (nothing seen), identical: 0
    assert float(trainer.callback_metrics["test/unseen_fraction"]) == pytest.approx(2 / 3)


def test_a_partly_seen_view_has_zero_confidence_exactly_where_unseen_and_chunks_agree() -> None:
    module = _module("mscvp").eval()
    batch = _batch("partial")
    with torch.no_grad():
        whole = module.evaluate(batch, num_levels=3)
        module.net.execution = {"max_warp_elements": 2000}  # warp in chunks of a few rows
        chunked = module.evaluate(batch, num_levels=3)
    seen = whole["levels"][-1]["seen"]
    fraction = float(whole["unseen_fraction"])
    assert 0.2 < fraction < 0.8 and fraction == pytest.approx(1 - seen.float().mean().item())
    assert (whole["confidence"][~seen] == 0).all() and (whole["confidence"][seen] > 0).all()
    for ours, theirs in zip(whole["levels"], chunked["levels"], strict=True):
        assert torch.equal(ours["seen"], theirs["seen"])
        assert torch.allclose(ours["depth"], theirs["depth"], atol=1e-3)
