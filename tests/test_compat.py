"""The faithful mode reproduces the official CVP-MVSNet / MSCVP-MVSNet fixtures (shared/fixtures/official)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from mscvp_lit.compat import (
    OfficialModel,
    convert_official_checkpoint,
    load_official_checkpoint,
    official_loss,
    official_loss_terms,
)
from mscvp_lit.compat.__main__ import main as compat_main

FIXTURES = Path(__file__).resolve().parents[2] / "shared" / "fixtures" / "official"
# gradients that are exactly zero in exact arithmetic (softmax over depth is shift-invariant)
ZERO_GRADIENTS = {"cost_reg_refine.prob0.bias"}

# Tolerances, set from the measured spread of the faithful networks against the fixtures over the CPU
# kernels they meet (`python scripts/fixture_spread.py`, README "Set-up"): threads 1 / 2, and the
# kernels of this Intel Xeon (AVX-512, AMX) or capped at AVX2 (ATen, oneDNN, MKL: what an AVX2-only CPU
# such as AMD Zen 2/3 runs; it reproduces the 0.9982 seen on an AMD EPYC for `prob_confidence`). Each
# bound is 3-5x the largest deviation measured in the official NCHW layout the faithful networks use;
# a single first-layer weight moved by 1e-3 still fails them (test_fixture_checks_detect_a_perturbed_weight).
# Largest measured deviation, official layout, 1-2 threads, AVX-512 / AVX2 kernels:
#   test depth 3.2e-3 mm, prob_confidence 3.2e-5, confidences 1.2e-5, cost_volumn 5.5e-6,
#   depth_index 8e-4 mm; train depth 3.0e-2 mm, loss 1.4e-7 relative, prob_confidence 2.0e-4
#   (0.19 % of pixels above 1e-4: a training-mode BatchNorm of random weights amplifies rounding, and the
#   confidence window jumps where the expected index crosses an integer), confidences 2.6e-4, first DHS2
#   plane 5.3e-3 mm, gradients 3.0e-3 relative L2 over all parameters (worst tensor 8.8e-3),
#   BatchNorm buffers 3.8e-6.
TEST_DEPTH_ATOL_MM = 1e-2
TRAIN_DEPTH_ATOL_MM = 1e-1
TEST_PROB_ATOL = 1e-4
TRAIN_PROB_ATOL = 1e-3
MOSTLY = 0.999  # fraction of values within the bound (a few discontinuous confidence windows may flip)
DEPTH_INDEX_ATOL_MM = 1e-2
TRAIN_DEPTH_INDEX_ATOL_MM = 5e-2
LOSS_RTOL = 1e-5
GRAD_REL_L2_ALL = 1e-2
GRAD_REL_L2_TENSOR = 1e-1


def _fixture(name: str) -> dict:
    path = FIXTURES / f"{name}.pt"
    if not path.is_file():
        pytest.skip(f"official fixture {path} is not available")
    return torch.load(path, weights_only=True)


def _weights(fixture: dict) -> dict[str, torch.Tensor]:
    return torch.load(FIXTURES / fixture["state_dict_file"], weights_only=True)["state_dict"]


def _model(fixture: dict, weights: dict[str, torch.Tensor] | None = None) -> OfficialModel:
    args = fixture["args"]
    model = OfficialModel(fixture["variant"], args["nsrc"], args["nscale"], args["mode"])
    model.load_state_dict(_weights(fixture) if weights is None else weights)
    return model


def _assert_depths(outputs: dict, fixture: dict, atol: float) -> None:
    expected = fixture["outputs"]["depth_est_list"]
    assert len(outputs["depth_est_list"]) == len(expected)
    for level, (ours, theirs) in enumerate(zip(outputs["depth_est_list"], expected)):
        assert ours.shape == theirs.shape, f"level {level}"
        err = (ours - theirs).abs().max().item()
        assert err <= atol, f"level {level}: max depth difference {err} mm > {atol} mm"


def _assert_mostly_close(ours: torch.Tensor, theirs: torch.Tensor, atol: float, fraction: float) -> None:
    assert ours.shape == theirs.shape
    close = ((ours - theirs).abs() <= atol).float().mean().item()
    assert close >= fraction, f"only {close:.5f} of the values are within {atol}"


def _check_test_fixture(model: OfficialModel, fixture: dict) -> None:
    model.eval()
    with torch.no_grad():
        outputs = model(**fixture["inputs"])
    _assert_depths(outputs, fixture, atol=TEST_DEPTH_ATOL_MM)
    ref = fixture["outputs"]
    _assert_mostly_close(outputs["prob_confidence"], ref["prob_confidence"], TEST_PROB_ATOL, MOSTLY)
    if fixture["variant"] == "mscvp_mvsnet":
        assert (outputs["depth_index"] - ref["depth_index"]).abs().max().item() <= DEPTH_INDEX_ATOL_MM
        _assert_mostly_close(outputs["confidences"][0], ref["confidences"][0], TEST_PROB_ATOL, MOSTLY)
        _assert_mostly_close(outputs["cost_volumn"][0], ref["cost_volumn"][0], TEST_PROB_ATOL, MOSTLY)
    coarse = fixture["intermediates"]["coarse_depth_hypos"]
    ours = outputs["network_output"]["levels"][0]["hypotheses"][:, :, 0, 0]  # the coarsest
    assert torch.allclose(ours, coarse, rtol=0, atol=1e-4)


def _check_train_fixture(model: OfficialModel, fixture: dict) -> None:
    model.train()
    outputs = model(**fixture["inputs"])
    _assert_depths(outputs, fixture, atol=TRAIN_DEPTH_ATOL_MM)
    ref = fixture["outputs"]
    if "prob_confidence" in ref:
        _assert_mostly_close(outputs["prob_confidence"], ref["prob_confidence"], TRAIN_PROB_ATOL, MOSTLY)
    if "confidences" in ref:
        _assert_mostly_close(outputs["confidences"][0], ref["confidences"][0], TRAIN_PROB_ATOL, MOSTLY)
    if "depth_index_first" in ref:
        first = outputs["depth_index"][:, 0] - ref["depth_index_first"]
        assert first.abs().max().item() <= TRAIN_DEPTH_INDEX_ATOL_MM

    terms = official_loss_terms(fixture["variant"], outputs, fixture["depth_gt_list"])
    for key, value in fixture["loss_terms"].items():
        if key in terms:
            assert terms[key].item() == pytest.approx(value, rel=LOSS_RTOL), key
    loss = official_loss(fixture["variant"], outputs, fixture["depth_gt_list"])
    assert loss.item() == pytest.approx(fixture["loss"].item(), rel=LOSS_RTOL)
    # the same loss from the official output keys alone (without the project's NetworkOutput)
    keys_only = {k: v for k, v in outputs.items() if k != "network_output"}
    again = official_loss(fixture["variant"], keys_only, fixture["depth_gt_list"])
    assert again.item() == pytest.approx(fixture["loss"].item(), rel=LOSS_RTOL)

    loss.backward()
    grads, expected = model.official_grads(), fixture["grads"]
    assert set(grads) == set(expected)
    num = sum(((grads[k] - expected[k]) ** 2).sum() for k in expected if k not in ZERO_GRADIENTS)
    den = sum((expected[k] ** 2).sum() for k in expected if k not in ZERO_GRADIENTS)
    assert (num / den).sqrt().item() <= GRAD_REL_L2_ALL
    for key, theirs in expected.items():
        ours = grads[key]
        assert ours is not None, key
        if key in ZERO_GRADIENTS:
            assert ours.abs().max().item() < 1e-2, key
            continue
        rel = ((ours - theirs).norm() / theirs.norm()).item()
        assert rel <= GRAD_REL_L2_TENSOR, f"{key}: relative gradient error {rel}"

    # BatchNorm running statistics after the forward
    state = model.official_state_dict()
    for key, value in fixture["bn_buffers_after_forward"].items():
        if key.endswith("num_batches_tracked"):
            assert int(state[key]) == int(value), key
        else:
            assert torch.allclose(state[key], value, rtol=1e-3, atol=1e-4), key


@pytest.mark.parametrize("name", ["cvp_mvsnet_test", "mscvp_mvsnet_test"])
def test_test_mode_fixture(name: str) -> None:
    fixture = _fixture(name)
    _check_test_fixture(_model(fixture), fixture)


def test_cvp_train_fixture() -> None:
    fixture = _fixture("cvp_mvsnet_train")
    _check_train_fixture(_model(fixture), fixture)


def test_mscvp_train_fixture() -> None:
    fixture = _fixture("mscvp_mvsnet_train")
    _check_train_fixture(_model(fixture), fixture)


@pytest.mark.parametrize(
    "name", ["cvp_mvsnet_test", "mscvp_mvsnet_test", "cvp_mvsnet_train", "mscvp_mvsnet_train"]
)
def test_fixture_checks_detect_a_perturbed_weight(name: str) -> None:
    """The tolerances above still catch a real deviation: one first-layer weight moved by 1e-3."""
    fixture = _fixture(name)
    weights = dict(_weights(fixture))
    key = "featurePyramid.conv0aa.0.weight"
    perturbed = weights[key].clone()
    perturbed.view(-1)[0] += 1e-3
    weights[key] = perturbed
    check = _check_train_fixture if fixture["args"]["mode"] == "train" else _check_test_fixture
    with pytest.raises(AssertionError):
        check(_model(fixture, weights), fixture)


def test_state_dict_round_trip_and_module_prefix() -> None:
    fixture = _fixture("cvp_mvsnet_test")
    model = _model(fixture)
    official = model.official_state_dict()
    weights = _weights(fixture)
    assert list(official) == list(weights) or set(official) == set(weights)
    for key, value in weights.items():
        assert torch.equal(official[key], value), key
    other = OfficialModel("cvp_mvsnet", 2, 3, "test")
    other.load_state_dict({f"module.{k}": v for k, v in weights.items()})
    assert all(torch.equal(a, b) for a, b in zip(other.state_dict().values(), model.state_dict().values()))


def test_strict_loading_lists_missing_and_unexpected_keys() -> None:
    model = OfficialModel("mscvp_mvsnet", 2, 3, "test")
    state = model.official_state_dict()
    state.pop("gamma_s2")
    state["bogus.weight"] = torch.zeros(1)
    with pytest.raises(
        RuntimeError, match=r"missing keys \['gamma_s2'\].*unexpected keys \['bogus.weight'\]"
    ):
        model.load_state_dict(state)


def test_unknown_variant_and_mode() -> None:
    with pytest.raises(ValueError, match="unknown official variant 'mvsnet'"):
        OfficialModel("mvsnet", 2, 3, "test")
    with pytest.raises(ValueError, match="'eval'"):
        OfficialModel("cvp_mvsnet", 2, 3, "eval")


def test_convert_cli_writes_lightning_checkpoint(tmp_path: Path) -> None:
    model = OfficialModel("mscvp_mvsnet", 2, 3, "test")
    with torch.no_grad():
        for p in model.parameters():
            p.normal_()
    legacy = tmp_path / "model_000010.ckpt"
    torch.save(
        {
            "epoch": 10,
            "model": {f"module.{k}": v for k, v in model.official_state_dict().items()},
            "optimizer": {},
        },
        legacy,
    )
    assert load_official_checkpoint(legacy)["epoch"] == 10
    out = tmp_path / "converted" / "lit.ckpt"
    assert compat_main(["convert", str(legacy), str(out), "--variant", "mscvp_mvsnet"]) == 0
    ckpt = torch.load(out, weights_only=True)
    for key in ("state_dict", "epoch", "global_step", "pytorch-lightning_version"):
        assert key in ckpt
    assert ckpt["epoch"] == 10
    assert all(k.startswith("net.") for k in ckpt["state_dict"])
    for key, value in model.net.state_dict().items():
        assert torch.equal(ckpt["state_dict"][f"net.{key}"], value), key
    assert not [p for p in out.parent.iterdir() if p.name.endswith(".tmp")]


def test_convert_rejects_bad_input(tmp_path: Path) -> None:
    assert (
        compat_main(
            ["convert", str(tmp_path / "missing.ckpt"), str(tmp_path / "o.ckpt"), "--variant", "cvp_mvsnet"]
        )
        == 1
    )
    bad = tmp_path / "bad.ckpt"
    torch.save({"epoch": 1, "model": {"foo": torch.zeros(1)}, "optimizer": {}}, bad)
    with pytest.raises(RuntimeError, match="unexpected keys"):
        convert_official_checkpoint(bad, tmp_path / "o.ckpt", "cvp_mvsnet")
    assert not (tmp_path / "o.ckpt").exists()


def test_convert_reads_the_fixture_state_dict_and_names_the_right_variant(tmp_path: Path) -> None:
    """The fixtures keep the state dict under ``state_dict`` beside provenance notes."""
    weights = FIXTURES / "mscvp_mvsnet_weights.pt"
    if not weights.is_file():
        pytest.skip(f"official fixture {weights} is not available")
    out = tmp_path / "converted.ckpt"
    assert compat_main(["convert", str(weights), str(out), "--variant", "mscvp_mvsnet"]) == 0
    assert all(k.startswith("net.") for k in torch.load(out, weights_only=True)["state_dict"])
    with pytest.raises(
        RuntimeError, match=r"and \d+ more.*looks like a mscvp_mvsnet state dict: use --variant"
    ):
        convert_official_checkpoint(weights, tmp_path / "o.ckpt", "cvp_mvsnet")


@pytest.mark.parametrize("net_config", ["cvp_official", "mscvp_official"])
def test_faithful_config_network_reproduces_test_fixture(net_config: str) -> None:
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from mscvp_lit.compat import official_to_project_state_dict

    variant = "cvp_mvsnet" if net_config == "cvp_official" else "mscvp_mvsnet"
    fixture = _fixture(f"{variant}_test")
    conf = Path(__file__).resolve().parents[1] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose(f"model/net/{net_config}")
    net = instantiate(cfg.model.net).eval()
    weights = _weights(fixture)
    net.load_state_dict(official_to_project_state_dict(variant, weights, list(net.state_dict())))
    inputs = fixture["inputs"]
    with torch.no_grad():
        out = net(
            torch.cat((inputs["ref_img"][:, None], inputs["src_imgs"]), 1),
            torch.cat((inputs["ref_in"][:, None], inputs["src_in"]), 1),
            torch.cat((inputs["ref_ex"][:, None], inputs["src_ex"]), 1),
            inputs["depth_min"],
            inputs["depth_max"],
        )
    _assert_depths(
        {"depth_est_list": [lv["depth"] for lv in out["levels"][::-1]]}, fixture, atol=TEST_DEPTH_ATOL_MM
    )
