"""The paper's protocol, read against the paper itself: per-level plans of the Table 2 and Table 3 rows,
the level reading (3 levels in training, 5 in evaluation, omega coarsest first), Table 4's Levels_E and
the AUF constants. The expected values are written out here from the paper, not derived from the configs.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import hydra
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig
from PIL import Image

from mscvp_lit.data.transforms import ViewTransform
from mscvp_lit.fusion import fusion_preset
from mscvp_lit.geometry.cameras import level_intrinsics

REPO = Path(__file__).resolve().parents[1]
CONF_DIR = REPO / "conf"
EVAL_STAGES = 5  # the paper evaluates DTU with L = 5

# Paper, "Implementation details": D^1 = 48 (whole range), D^2 = 32, D^3 = 8, the same in every stage of
# evaluation; "Effectiveness of Multi-strategies": DHS1 samples ranges [40, 20, 10, 5] from the 2nd to
# the 5th stage; "DHS1+DHS2" / "DHS1+DHS3" use that single strategy from the 2nd to the 5th stage;
# multi-strategies: DHS2 at the 2nd stage, DHS3 after. U^2Net: one UNet for the 1st and 2nd stages
# (long range), another for the rest; AUF at the 2nd stage. Table 2's rows use U^2Net without AUF (its
# DHS1+DHS2+DHS3 row has the numbers of Table 3's CVP-MS-U^2Net).
COUNTS = [48, 32, 8, 8, 8]
CVP_COUNTS = [48, 8, 8, 8, 8]  # CVP-MVSNet: 8 epipolar hypotheses at every finer stage
MS = ["dhs1", "dhs2", "dhs3", "dhs3", "dhs3"]
CVP = ["dhs1", "dhs3", "dhs3", "dhs3", "dhs3"]
U2NET = ["long_range", "long_range", "refine", "refine", "refine"]
SHARED = ["shared"] * EVAL_STAGES

# row -> (strategies per stage, hypotheses per stage, UNet per stage, AUF at the 2nd stage)
PAPER_ROWS: dict[str, tuple[list[str], list[int], list[str], bool]] = {
    # Table 2
    "strategy_dhs1": (["dhs1"] * 5, COUNTS, U2NET, False),
    "strategy_dhs1_dhs2": (["dhs1", "dhs2", "dhs2", "dhs2", "dhs2"], COUNTS, U2NET, False),
    "strategy_dhs1_dhs3": (CVP, COUNTS, U2NET, False),
    "strategy_dhs1_dhs2_dhs3": (MS, COUNTS, U2NET, False),
    # Table 3: check marks MS / U^2Net / AUF
    "ablation_cvp": (CVP, CVP_COUNTS, SHARED, False),
    "ablation_ms": (MS, COUNTS, SHARED, False),
    "ablation_u2net": (CVP, CVP_COUNTS, U2NET, False),
    "ablation_ms_auf": (MS, COUNTS, SHARED, True),
    "ablation_ms_u2net": (MS, COUNTS, U2NET, False),
    "ablation_ours": (MS, COUNTS, U2NET, True),
}
DHS1_RANGES = [40.0, 20.0, 10.0, 5.0]  # stages 2..5
# Table 4: Coarsest Res_E label -> Levels_E
TABLE4_LEVELS_E = {"25x18": 6, "50x37": 5, "100x74": 4, "200x148": 3}


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def _compose(*overrides: str) -> DictConfig:
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("main", overrides=[*overrides, f"data.root={REPO}"])


def _unet_names(net: object) -> dict[int, str]:
    regularizers = net.regularizers  # type: ignore[attr-defined]
    children = dict(regularizers.named_children())
    if len(children) == 1:
        return {id(module): "shared" for module in children.values()}
    return {id(module): name for name, module in children.items()}


@pytest.mark.parametrize("row", sorted(PAPER_ROWS))
def test_row_plans_match_the_paper(row: str) -> None:
    strategies, counts, unets, auf = PAPER_ROWS[row]
    cfg = _compose(f"experiment={row}")
    net = hydra.utils.instantiate(cfg.model.net)
    names = _unet_names(net)
    got_strategies, got_counts, got_unets = [], [], []
    for stage in range(EVAL_STAGES):
        entry = net.plan.entry(stage)
        got_strategies.append(entry.strategy.name)
        got_counts.append(entry.num_hypotheses)
        got_unets.append(names[id(net.regularizers.select(entry.regularizer_role))])
    assert got_strategies == strategies
    assert got_counts == counts
    assert got_unets == unets
    assert (net.auf is not None) == auf
    assert net.plan.auf_stage == (1 if auf else net.plan.auf_stage)
    if auf:
        assert net.auf.in_channels == counts[1]
    if row == "strategy_dhs1":
        widths = [net.plan.entry(s).strategy.ranges[s - 1] for s in range(1, EVAL_STAGES)]
        assert widths == DHS1_RANGES


def test_default_protocol_trains_three_levels_and_evaluates_five() -> None:
    cfg = _compose("experiment=main_dtu")
    assert cfg.model.net.num_levels == 3
    assert cfg.model.test_num_levels == 5
    assert list(cfg.model.loss.level_weights) == [0.5, 1.0, 2.0]  # omega^1..omega^3
    module = hydra.utils.instantiate(cfg.model)
    assert module.test_num_levels == 5 and module.test_batchnorm == "batch"


def test_resolution_label_reading_is_one_switch() -> None:
    cfg = _compose("experiment=main_dtu", "protocol/levels=resolution_labels")
    assert cfg.model.net.num_levels == 4
    assert cfg.model.test_num_levels == 6
    assert len(cfg.model.loss.level_weights) == 4
    hydra.utils.instantiate(cfg.model)  # the weights fit the level count
    blended = _compose("experiment=main_blendedmvs", "protocol/levels=resolution_labels")
    assert (blended.model.net.num_levels, blended.model.test_num_levels) == (4, 6)


@pytest.mark.parametrize("reading", ["released", "resolution_labels"])
@pytest.mark.parametrize("label", sorted(TABLE4_LEVELS_E))
def test_table4_evaluation_levels(label: str, reading: str) -> None:
    extra = 0 if reading == "released" else 1
    for train in ("40x32", "20x16"):
        cfg = _compose(f"experiment=table4_eval_{train}_{label}", f"protocol/levels={reading}")
        assert cfg.model.test_num_levels == TABLE4_LEVELS_E[label] + extra


def test_weights_of_another_length_are_refused_at_start_up() -> None:
    cfg = _compose("experiment=main_dtu", "model.net.num_levels=4")
    with pytest.raises(
        Exception, match=r"level_weights has 3 entries .* but model.net.num_levels trains 4 levels"
    ):
        hydra.utils.instantiate(cfg.model)


@pytest.mark.parametrize(
    ("net", "alpha", "beta", "scale"), [("mscvp", 13.0, 9.0, 1.0), ("mscvp_official", 1.0, 1.0, 5.0)]
)
def test_auf_constants(net: str, alpha: float, beta: float, scale: float) -> None:
    """The paper recipe: alpha_c = 13, beta_c = 9; the released code: 1, 1 and its scale 5."""
    cfg = _compose(f"model/net={net}")
    head = hydra.utils.instantiate(cfg.model.net).auf
    assert (head.alpha_c.item(), head.beta_c.item(), head.scale) == (alpha, beta, scale)


@pytest.mark.parametrize("net", ["cvp_official", "mscvp_official"])
def test_official_networks_evaluate_as_the_released_eval_script(net: str) -> None:
    cfg = _compose(f"model/net={net}")
    module = hydra.utils.instantiate(cfg.model)
    assert module.test_num_levels == 5  # eval.sh: --nscale=5
    assert module.test_batchnorm == "batch"  # eval.py never calls model.eval()
    override = hydra.utils.instantiate(_compose(f"model/net={net}", "model.test_batchnorm=running").model)
    assert override.test_batchnorm == "running"


# ---------------------------------------------------------------------------------------------------
# Differences between the paper, the released code and the project, one default each (the entries of
# experiments/README.md, "Interpretations"). Released: SibylGao/MSCVP-MVSNet at c451fef.


def _holey_depth() -> np.ndarray:
    """A 256x320 DTU-like depth map [H,W] float32 (mm) with holes (0) of several shapes."""
    rng = np.random.default_rng(3)
    ys, xs = np.mgrid[0:256, 0:320].astype(np.float32)
    depth = 600.0 + 0.8 * xs + 0.5 * ys + rng.normal(0.0, 2.0, (256, 320)).astype(np.float32)
    depth[40:95, 60:150] = 0.0  # a large hole
    depth[:, :9] = 0.0  # a border without ground truth
    depth[180:, 230:] = 0.0
    depth[rng.random((256, 320)) < 0.03] = 0.0  # scattered missing pixels
    depth[120:180, 200:260] += 300.0  # a depth edge
    return depth.astype(np.float32)


def _released_pyramid(depth: np.ndarray, levels: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The released dtu_satge3_jiayu.py rule restated: PIL bicubic resize to floor(size / 2^i), keep > 0."""
    image = Image.fromarray(depth)
    out = []
    for scale in range(1, levels):
        width, height = (np.array(image.size) / 2**scale).astype(int)
        down = np.array(image.resize((int(width), int(height)), Image.BICUBIC))
        out.append((down, down > 0))
    return out


def test_item1_released_ground_truth_pyramid_is_bicubic_and_positive() -> None:
    depth = _holey_depth()
    loss = hydra.utils.instantiate(_compose("model/loss=released").model.loss)
    assert loss.gt_pyramid == "bicubic"
    sizes = [(64, 80), (128, 160), (256, 320)]  # coarsest first, as the network's levels
    levels = [{"depth": torch.zeros(1, *size)} for size in sizes]
    depth_t = torch.from_numpy(depth)[None]
    got = loss.level_ground_truth(levels, depth_t, depth_t > 0)
    expected = _released_pyramid(depth, 3)[::-1]  # coarsest first
    for (gt, valid), (ref_depth, ref_valid) in zip(got[:2], expected):
        assert torch.equal(valid[0], torch.from_numpy(ref_valid))
        np.testing.assert_allclose(gt[0][valid[0]].numpy(), ref_depth[ref_valid], rtol=0, atol=2e-3)
    assert torch.equal(got[2][0], depth_t) and torch.equal(got[2][1], depth_t > 0)
    # the paper recipe samples (nearest): on this map the two rules give targets > 10 mm apart
    paper = hydra.utils.instantiate(_compose().model.loss)
    assert paper.gt_pyramid == "nearest"
    near_gt, near_valid = paper.level_ground_truth(levels, depth_t, depth_t > 0)[0]
    both = near_valid & got[0][1]
    assert float(((near_gt - got[0][0]).abs()[both] > 10.0).float().mean()) > 0.01
    assert hydra.utils.instantiate(_compose("model/loss=cvp").model.loss).gt_pyramid == "bicubic"


@pytest.mark.parametrize(("net", "interval"), [("mscvp", None), ("cvp", None), ("mscvp_official", 6.8085)])
def test_item2_dhs3_training_interval(net: str, interval: float | None) -> None:
    """Paper: DHS3 is parameter-free (the geometric interval); the released training: 6.8085 mm."""
    plan = hydra.utils.instantiate(_compose(f"model/net={net}").model.net).plan
    assert plan.entry(2).strategy.train_interval == interval


def test_item3_stage2_counts_differ_between_table2_and_table3_and_swap_with_one_override() -> None:
    def stage2(*overrides: str) -> int:
        return hydra.utils.instantiate(_compose(*overrides).model.net).plan.entry(1).num_hypotheses

    assert stage2("experiment=strategy_dhs1_dhs3") == 32
    assert stage2("experiment=ablation_cvp") == stage2("experiment=ablation_u2net") == 8
    assert stage2("experiment=ablation_cvp", "model/net/plan=dhs1_dhs3") == 32
    assert stage2("experiment=strategy_dhs1_dhs3", "model/net/plan=cvp") == 8


def test_item4_auf_squared_reading_is_a_switch() -> None:
    head = hydra.utils.instantiate(_compose("model/net/auf=paper_squared").model.net).auf
    assert head.alpha_c.item() == pytest.approx(13.0**0.5) and head.beta_c.item() == pytest.approx(3.0)
    assert hydra.utils.instantiate(_compose().model.net).auf.alpha_c.item() == 13.0


@pytest.mark.parametrize("loss", ["paper", "released", "cvp"])
def test_item5_regression_is_smooth_l1_by_default_and_l1_on_request(loss: str) -> None:
    assert hydra.utils.instantiate(_compose(f"model/loss={loss}").model.loss).regression == "smooth_l1"
    recipe = hydra.utils.instantiate(
        _compose(
            f"model/loss={loss}", "model.loss.regression=l1", "model.loss.level_weights=[1.0]"
        ).model.loss
    )
    est = torch.tensor([[[500.0, 600.0], [700.0, 800.4]]], dtype=torch.float64)
    gt = torch.tensor([[[503.0, 600.5], [0.0, 800.0]]], dtype=torch.float64)
    valid = gt > 450
    terms = recipe({"levels": [{"depth": est}]}, gt, valid)  # type: ignore[arg-type]
    assert terms["stage0_sl1"].item() == pytest.approx((3.0 + 0.5 + 0.4) / 3, rel=1e-6)


def test_item6_dhs2_band_is_the_released_form() -> None:
    """Released: (gamma + 1) * 1.5 * std + beta, gamma = beta = 0 at the start (paper eq. 2: alpha, beta
    learned, initialised 0); clamped inside the depth range except in the faithful network."""
    paper = hydra.utils.instantiate(_compose().model.net).plan.entry(1).strategy
    official = hydra.utils.instantiate(_compose("model/net=mscvp_official").model.net).plan.entry(1).strategy
    for strategy in (paper, official):
        assert (strategy.name, strategy.lam, strategy.gamma.item(), strategy.beta.item()) == (
            "dhs2",
            1.5,
            0.0,
            0.0,
        )
    assert paper.keep_valid and not official.keep_valid


@pytest.mark.parametrize("net", ["mscvp_official", "cvp_official", "mscvp"])
def test_item7_dtu_runs_fuse_with_fusibile(net: str) -> None:
    """Both released pipelines (fusion/fusion.sh) and the paper fuse DTU with fusibile 0.8 / 0.13 / 3."""
    cfg = _compose("data=dtu", f"model/net={net}")
    assert cfg.callbacks.test_export.fusion == "fusibile"
    assert cfg.callbacks.test_export.fusion_overrides is None
    settings = fusion_preset("fusibile")
    assert (settings.conf_threshold, settings.disp_threshold, settings.min_views) == (0.8, 0.13, 3)


def test_item8_fusibile_fuses_the_depth_maps_rows_by_default() -> None:
    assert fusion_preset("fusibile").image_rows is None  # the released depthfusion.py: 1200 (image_rows=1200)
    assert _compose("experiment=main_dtu").callbacks.test_export.fusion_overrides is None


def test_item9_intrinsics_follow_the_released_scale_rule_by_default() -> None:
    cfg = _compose("experiment=main_dtu")
    assert cfg.data.intrinsics_convention == "scale" and cfg.model.net.level_intrinsics == "scale"
    assert _compose("model/net=mscvp_official").model.net.level_intrinsics == "scale"
    k = np.array([[100.0, 0.0, 80.0], [0.0, 100.0, 64.0], [0.0, 0.0, 1.0]])
    up = {
        c: ViewTransform.create([256, 320], None, interpolation="nearest", intrinsics_convention=c)
        for c in ("scale", "pixel_centres")
    }
    assert up["scale"].intrinsics(k, 128, 160)[0, 2] == 160.0
    assert up["pixel_centres"].intrinsics(k, 128, 160)[0, 2] == 160.5  # 2c + 0.5
    kt = torch.from_numpy(k)
    assert level_intrinsics(kt, 256, 128)[0, 2].item() == 40.0
    assert level_intrinsics(kt, 256, 128, "pixel_centres")[0, 2].item() == 39.75  # c/2 - 0.25
    assert level_intrinsics(kt, 256, 64, "pixel_centres")[1, 2].item() == 64.0 / 4 - 0.375


def test_item10_paper_recipe_trains_forty_epochs_from_scratch() -> None:
    """The released model comes from a restarted run (train.sh --loadckpt model_000039.ckpt, a fresh
    schedule); the paper recipe trains 40 epochs from scratch; init_from=<ckpt> reproduces a restart."""
    cfg = _compose("experiment=main_dtu")
    assert cfg.init_from is None and cfg.ckpt_path is None and cfg.trainer.max_epochs == 40
    assert list(cfg.model.scheduler.milestones) == [10, 12, 14, 20]


def test_item11_training_images_are_the_160x128_set_upsampled_by_nearest() -> None:
    cfg = _compose("experiment=main_dtu")
    assert list(cfg.data.train_resize) == [256, 320] and cfg.data.image_interpolation == "nearest"


@pytest.mark.parametrize(("loss", "gamma"), [("paper", 5.0), ("released", 50.0)])
def test_item12_focal_gamma(loss: str, gamma: float) -> None:
    assert _compose(f"model/loss={loss}").model.loss.focal_gamma == gamma


def test_item13_no_reference_to_a_document_outside_the_repository() -> None:
    pattern = re.compile(r"SPEC (section|\d)")
    hits = [
        str(path.relative_to(REPO))
        for folder in ("conf", "src", "tests", "experiments", "bench")
        for path in (REPO / folder).rglob("*")
        if path.suffix in (".py", ".yaml", ".md") and pattern.search(path.read_text())
    ]
    hits += ["README.md"] if pattern.search((REPO / "README.md").read_text()) else []
    assert hits == []
    assert "6 (7)" not in (REPO / "experiments" / "README.md").read_text()


# Every paper row and main_blendedmvs composes the paper's recipe: the loss of eq. 6 with its constants,
# eq. 6's level weights, one source pixel between DHS3 hypotheses, the paper's D per stage, training
# from scratch. row -> (hypotheses per trained level, test-time levels). Table 4's evaluations test
# with Levels_E; every other DTU row with the paper's L = 5.
_T4 = {
    f"table4_eval_{t}_{e}": (COUNTS[:3], n) for t in ("20x16", "40x32") for e, n in TABLE4_LEVELS_E.items()
}
PAPER_RECIPE_ROWS: dict[str, tuple[list[int], int]] = {
    **{row: (counts[:3], EVAL_STAGES) for row, (_, counts, _, _) in PAPER_ROWS.items()},
    "main_dtu": (COUNTS[:3], EVAL_STAGES),
    "main_blendedmvs": (COUNTS[:3], EVAL_STAGES),
    "table4_train_20x16": (COUNTS[:3], EVAL_STAGES),
    "table4_train_40x32": (COUNTS[:3], EVAL_STAGES),
    **_T4,
}


@pytest.mark.parametrize("row", sorted(PAPER_RECIPE_ROWS))
def test_every_paper_row_composes_the_papers_loss_and_settings(row: str) -> None:
    from mscvp_lit.losses.recipes import PaperLoss

    counts, test_levels = PAPER_RECIPE_ROWS[row]
    cfg = _compose(f"experiment={row}")
    loss = hydra.utils.instantiate(cfg.model.loss)
    assert type(loss) is PaperLoss, type(loss)
    assert (loss.lambda_sf, loss.lambda_c, loss.focal_gamma) == (10.0, 80.0, 5.0)
    assert loss.level_weights == [0.5, 1.0, 2.0]
    assert loss.regression == "smooth_l1"
    net = hydra.utils.instantiate(cfg.model.net)
    assert net.num_levels == 3
    assert [net.plan.entry(s).num_hypotheses for s in range(3)] == counts
    for stage in range(max(test_levels, 3)):
        strategy = net.plan.entry(stage).strategy
        if strategy.name == "dhs3":
            assert strategy.pixel_interval == 1.0, f"stage {stage}"
            assert strategy.train_interval is None, f"stage {stage}"
    assert cfg.model.test_num_levels == test_levels
    assert cfg.get("init_from") is None


# The released code against the paper, third pass (experiments/README.md): each entry's default and switch.


@pytest.mark.parametrize("row", sorted(PAPER_RECIPE_ROWS))
def test_third_pass_item1_dtu_rows_use_the_default_dhs3_solver(row: str) -> None:
    """Measured on the DTU protocol, the default solver is at least as good: every row keeps it."""
    net = hydra.utils.instantiate(_compose(f"experiment={row}").model.net)
    solvers = {
        net.plan.entry(s).strategy.solver for s in range(5) if net.plan.entry(s).strategy.name == "dhs3"
    }
    assert solvers == (set() if row in ("strategy_dhs1", "strategy_dhs1_dhs2") else {"least_squares"})


@pytest.mark.parametrize(("overrides", "solver"), [
    (("model/net=cvp_official",), "official"),
    (("model/net=mscvp_official",), "official"),
    (("model.net.plan.levels.stage3.strategy.solver=official",), "official"),
    (("model/net=cvp_official", "model.net.plan.levels.stage2.strategy.solver=least_squares"), "least_squares"),
])  # fmt: skip
def test_third_pass_item1_faithful_networks_use_the_released_rule_and_it_is_one_switch(
    overrides: tuple[str, ...], solver: str
) -> None:
    net = hydra.utils.instantiate(_compose(*overrides).model.net)
    solvers = {
        net.plan.entry(s).strategy.solver for s in range(5) if net.plan.entry(s).strategy.name == "dhs3"
    }
    assert solvers == {solver}


def test_third_pass_item2_table2_rows_have_no_auf_and_one_override_adds_it() -> None:
    """Released models/dhs1_dhs2.py keeps the AUF head; Table 2's rows are the no-AUF network."""
    row = hydra.utils.instantiate(_compose("experiment=strategy_dhs1_dhs2").model.net)
    assert row.auf is None
    with_auf = hydra.utils.instantiate(
        _compose("experiment=strategy_dhs1_dhs2", "model/net/auf=paper").model.net
    )
    assert with_auf.auf is not None and with_auf.auf.in_channels == 32 and with_auf.plan.auf_stage == 1


def test_third_pass_item3_the_final_plan_is_dhs1_dhs2_dhs3_in_the_papers_order() -> None:
    """Released dhs1_dhs2_dhs3.py runs DHS3 before DHS2; the paper's row (and the final plan) DHS2 first."""
    net = hydra.utils.instantiate(_compose("experiment=strategy_dhs1_dhs2_dhs3").model.net)
    assert [net.plan.entry(s).strategy.name for s in range(3)] == ["dhs1", "dhs2", "dhs3"]
    assert _compose("model/net/plan=dhs1_dhs2_dhs3").model.net.plan == _compose().model.net.plan


def test_third_pass_item4_lambda_sf_is_the_papers_and_the_released_weight_is_a_switch() -> None:
    assert hydra.utils.instantiate(_compose().model.loss).lambda_sf == 10.0
    released = hydra.utils.instantiate(_compose("model/loss=released").model.loss)
    assert (released.lambda_focal, released.lambda_confidence) == (1.0, 80.0)
    assert hydra.utils.instantiate(_compose("model.loss.lambda_sf=1").model.loss).lambda_sf == 1.0


@pytest.mark.parametrize(
    ("net", "rule"), [("mscvp", "coarser"), ("mscvp_official", "official"), ("cvp_official", "official")]
)
def test_third_pass_item5_unseen_pixels(net: str, rule: str) -> None:
    assert hydra.utils.instantiate(_compose(f"model/net={net}").model.net).unseen_pixels == rule


def test_third_pass_item6_target_floor_is_one_interval_and_zero_gives_the_papers_spread() -> None:
    assert hydra.utils.instantiate(_compose("experiment=main_dtu").model.loss).min_sigma_intervals == 1.0
    paper = hydra.utils.instantiate(_compose("model.loss.min_sigma_intervals=0").model.loss)
    assert paper.min_sigma_intervals == 0.0


def test_third_pass_item8_table4_evaluates_the_end_of_training() -> None:
    from omegaconf import OmegaConf

    cfg = _compose("experiment=table4_eval_40x32_50x37")
    assert str(OmegaConf.to_container(cfg, resolve=False)["ckpt_path"]).endswith("/checkpoints/last.ckpt")
