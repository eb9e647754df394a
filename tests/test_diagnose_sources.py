"""The source-view ablation (python -m mscvp_lit.diagnose sources): its three inputs, its verdict on a
network that matches and on one that does not, and the command line on the built-in scenes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import torch

from helpers import REPO, SUBPROCESS_TIMEOUT_S, cli_env, run_cli
from mscvp_lit.diagnose.sources import (
    MODES,
    ablation_inputs,
    format_table,
    no_parallax,
    run_ablation,
    wrong_sources,
)
from mscvp_lit.types import MVSBatch, NetworkOutput


def _sample(index: int, height: int = 8, width: int = 12) -> dict[str, Any]:
    """A 3-view sample whose source images encode its depth (a "scene" only matching can read)."""
    depth = 1000.0 + 100.0 * index
    images = torch.rand(3, 3, height, width, generator=torch.Generator().manual_seed(index))
    images[1:] = depth / 10000.0
    extrinsics = torch.eye(4).expand(3, 4, 4).clone()
    extrinsics[1:, 0, 3] = torch.tensor([-10.0, 10.0]) * (index + 1)
    return {
        "images": images,
        "intrinsics": torch.eye(3).expand(3, 3, 3).clone() * (index + 2),
        "extrinsics": extrinsics,
        "depth_min": torch.tensor(500.0, dtype=torch.float64),
        "depth_max": torch.tensor(3000.0, dtype=torch.float64),
        "depth": torch.full((height, width), depth),
        "mask": torch.ones(height, width, dtype=torch.bool),
        "scan": "s",
        "view_ids": torch.tensor([index, index + 1, index + 2]),
    }


DATASET = [_sample(i) for i in range(6)]


def _output(depth: torch.Tensor, batch: MVSBatch) -> NetworkOutput:
    hyps = torch.linspace(500.0, 3000.0, 4).view(1, 4, 1, 1).expand(1, 4, *depth.shape[-2:])
    level = {
        "depth": depth,
        "hypotheses": hyps,
        "prob": torch.full_like(hyps, 0.25),
        "logits": hyps,
        "strategy": "t",
    }
    return {"depth": depth, "confidence": depth, "levels": [level]}  # type: ignore[typeddict-item]


def matcher(batch: MVSBatch) -> NetworkOutput:
    """Reads the depth off the source images where they differ from the reference (parallax)."""
    images = batch["images"]
    if torch.equal(images[:, 1], images[:, 0]):
        return _output(torch.full_like(batch["depth"], 1750.0), batch)
    return _output(images[:, 1].mean(1) * 10000.0, batch)


def prior(batch: MVSBatch) -> NetworkOutput:
    """Predicts one depth whatever it sees."""
    return _output(torch.full_like(batch["depth"], 1200.0), batch)


def test_the_three_inputs_differ_as_they_should() -> None:
    inputs = ablation_inputs(DATASET, 1)  # type: ignore[arg-type]
    true, wrong, same = inputs["true"], inputs["wrong"], inputs["no_parallax"]
    other = DATASET[(1 + 3) % 6]
    assert torch.equal(wrong["images"][0, 0], true["images"][0, 0])  # the reference stays
    assert torch.equal(wrong["images"][0, 1:], other["images"][1:])  # another frame's sources
    assert not torch.equal(wrong["images"], true["images"])
    for key in ("intrinsics", "extrinsics", "depth"):  # right cameras, same ground truth
        assert torch.equal(wrong[key], true[key])
    for key in ("images", "intrinsics", "extrinsics"):  # the reference as every source
        assert torch.equal(same[key], true[key][:, :1].expand_as(true[key]))
    assert not torch.equal(same["extrinsics"], true["extrinsics"])
    with pytest.raises(ValueError, match="differ in shape"):
        wrong_sources(true, no_parallax(ablation_inputs([_sample(0, 4, 4), _sample(1, 4, 4)], 0)["true"]))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least 2 samples"):
        ablation_inputs(DATASET[:1], 0)  # type: ignore[arg-type]


def test_a_matching_network_uses_its_sources_and_a_prior_does_not() -> None:
    matched = run_ablation(matcher, DATASET)  # type: ignore[arg-type]
    assert matched.samples == 6 and set(matched.modes) == set(MODES)
    assert matched.modes["true"].mae < 1e-3 < matched.modes["wrong"].mae
    assert matched.uses_sources and matched.gain_over_wrong > 0.99
    blind = run_ablation(prior, DATASET)  # type: ignore[arg-type]
    assert blind.modes["true"].mae == blind.modes["wrong"].mae == blind.modes["no_parallax"].mae
    assert not blind.uses_sources and blind.gain_over_wrong == 0.0
    table = format_table(blind, unit="mm")
    assert "does NOT use its source views" in table and "stage0 entropy" in table
    assert len(table.splitlines()) == 2 + len(MODES) + 1
    assert json.loads(json.dumps(matched.to_dict()))["uses_sources"] is True
    only = run_ablation(prior, DATASET, max_samples=2)  # type: ignore[arg-type]
    assert only.samples == 2


def test_the_command_prints_the_table_and_writes_json(tmp_path: Path) -> None:
    out = tmp_path / "ablation.json"
    result = run_cli(
        "sources",
        "--untrained",
        "--max-samples",
        "2",
        "--json",
        str(out),
        module="mscvp_lit.diagnose",
        timeout=SUBPROCESS_TIMEOUT_S,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "no_parallax" in result.stdout and "stage2 band" in result.stdout
    payload = json.loads(out.read_text())
    assert payload["samples"] == 2 and set(payload["modes"]) == set(MODES)
    assert len(payload["modes"]["true"]["stages"]) == 3
    # no parallax is a different input: a different answer even from an untrained network
    assert payload["modes"]["no_parallax"]["mae"] != payload["modes"]["true"]["mae"]


def test_levels_evaluates_with_another_pyramid_depth_and_refuses_too_few(tmp_path: Path) -> None:
    out = tmp_path / "four.json"
    args = ("sources", "--untrained", "--max-samples", "1")
    four = run_cli(
        *args, "--levels", "4", "--json", str(out), module="mscvp_lit.diagnose", timeout=SUBPROCESS_TIMEOUT_S
    )
    assert four.returncode == 0, four.stderr[-2000:]
    payload = json.loads(out.read_text())
    assert payload["levels"] == 4 and len(payload["modes"]["true"]["stages"]) == 4
    assert "4 levels" in four.stdout
    few = run_cli(*args, "--levels", "2", module="mscvp_lit.diagnose", timeout=SUBPROCESS_TIMEOUT_S)
    assert few.returncode == 2 and "--levels 2" in few.stderr and "at least 3" in few.stderr


def test_the_command_names_a_missing_checkpoint(tmp_path: Path) -> None:
    missing = tmp_path / "nope.ckpt"
    result = run_cli(
        "sources", "--ckpt", str(missing), module="mscvp_lit.diagnose", timeout=SUBPROCESS_TIMEOUT_S
    )
    assert result.returncode == 2 and str(missing) in result.stderr and "does not exist" in result.stderr
    neither = run_cli("sources", module="mscvp_lit.diagnose", timeout=SUBPROCESS_TIMEOUT_S)
    assert neither.returncode == 2 and "--ckpt" in neither.stderr


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="measured at commit bf8182c: the trained main job does not meet the verdict's criterion "
    "(>= 15 % below wrong sources and below no parallax) on the built-in validation scene; open",
)
def test_the_trained_main_job_uses_its_sources_and_an_untrained_network_does_not(tmp_path: Path) -> None:
    """The main job (built-in scenes, 2 epochs) learns to match: the ablation must say so."""
    run_dir = tmp_path / "main"
    trained = run_cli("logger=csv", "test=false", f"hydra.run.dir={run_dir}", timeout=SUBPROCESS_TIMEOUT_S)
    assert trained.returncode == 0, trained.stderr[-2000:]
    ckpt = run_dir / "checkpoints" / "last.ckpt"

    def ablate(*args: str) -> dict[str, Any]:
        out = tmp_path / f"{len(args)}.json"
        done = subprocess.run(
            [sys.executable, "-m", "mscvp_lit.diagnose", "sources", *args, "--json", str(out)],
            cwd=REPO,
            env=cli_env(),
            capture_output=True,
            text=True,
            timeout=SUBPROCESS_TIMEOUT_S,
            check=False,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        return json.loads(out.read_text())

    after, before = ablate("--ckpt", str(ckpt)), ablate("--untrained")
    assert after["uses_sources"], after
    assert not before["uses_sources"], before
    assert after["modes"]["true"]["mae"] < before["modes"]["true"]["mae"]


def test_the_command_names_a_device_it_cannot_use() -> None:
    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA device")
    result = run_cli(
        "sources",
        "--untrained",
        "--device",
        "cuda",
        module="mscvp_lit.diagnose",
        timeout=SUBPROCESS_TIMEOUT_S,
    )
    assert result.returncode == 2 and "--device cuda" in result.stderr and "no CUDA device" in result.stderr


def test_the_command_names_a_device_string_torch_does_not_know() -> None:
    result = run_cli(
        "sources", "--untrained", "--device", "gpu", module="mscvp_lit.diagnose", timeout=SUBPROCESS_TIMEOUT_S
    )
    assert result.returncode == 2 and "--device gpu: not a torch device" in result.stderr, result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.gpu
def test_the_ablation_on_cuda_matches_the_cpu(tmp_path: Path) -> None:
    """``--device cuda`` evaluates the same network on the same samples: the same MAEs to float precision."""
    results = {}
    for device in ("cpu", "cuda"):
        out = tmp_path / f"{device}.json"
        done = run_cli(
            "sources",
            "--untrained",
            "--max-samples",
            "2",
            "--device",
            device,
            "--json",
            str(out),
            module="mscvp_lit.diagnose",
            timeout=SUBPROCESS_TIMEOUT_S,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        results[device] = json.loads(out.read_text())
    for mode in MODES:
        cpu, cuda = results["cpu"]["modes"][mode]["mae"], results["cuda"]["modes"][mode]["mae"]
        # TF32 convolutions (torch's CUDA default) round to ~1e-3 per op; a batch moved wrongly is off by far more
        assert cuda == pytest.approx(cpu, rel=1e-2), mode
