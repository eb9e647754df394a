"""The paper's protocol, read against the paper itself: per-level plans of the Table 2 and Table 3 rows,
the level reading (3 levels in training, 5 in evaluation, omega coarsest first), Table 4's Levels_E and
the AUF constants. The expected values are written out here from the paper, not derived from the configs.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import hydra
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig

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
