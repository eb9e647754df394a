"""Benchmark harness: inputs, record schema, atomic results, the CLI and a tiny real measurement."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from bench import cli, precision, stages
from bench.forward import ForwardSpec, RunOptions, run_feature_variants, run_forward
from bench.inputs import DTU_DEPTH_MAX, DTU_DEPTH_MIN, SCENE_DISTANCE, dtu_like_batch, project
from bench.machine import GemmSpec, run_gemm_peak
from bench.pointclouds import nearest_sources, plane_depths
from bench.reconstruct import ReconstructSpec, run_reconstruct_view
from bench.registry import RECORDS, Record, select_records
from bench.report import (
    RecordError,
    format_profile,
    format_table,
    read_records,
    validate_record,
    write_records,
)
from helpers import SUBPROCESS_TIMEOUT_S

REPO = Path(__file__).resolve().parents[1]

REQUIRED_NAMES = {
    "forward_320x256_v5_l3_default",
    "forward_640x512_v5_l4_default",
    "forward_640x512_v5_l4_faithful",
    "forward_640x512_v5_l4_default_bf16",
    "forward_1600x1184_v5_l6_default",
    "train_step_320x256_v3_b2",
    "loader_dtu_320x256",
    "fusion_1600x1184",
    "dtu_eval",
    "reconstruct_view_384x256",
}


def run_cli(
    *args: str, timeout: float = SUBPROCESS_TIMEOUT_S, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "bench", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
        env=None if env is None else {**os.environ, **env},
    )


@pytest.fixture
def bf16_native(monkeypatch: pytest.MonkeyPatch) -> None:
    """The CPU counts as one with bf16 instructions (the tiny bf16 shapes are cheap even where emulated)."""
    monkeypatch.setattr(precision.hardware, "cpu_has_native_bf16", lambda **_: True)


@pytest.fixture
def bf16_emulated(monkeypatch: pytest.MonkeyPatch) -> None:
    """The CPU counts as one without bf16 instructions (as an AVX2-only or older AVX-512 CPU)."""
    monkeypatch.setattr(precision.hardware, "cpu_has_native_bf16", lambda **_: False)


def ok_record(**overrides: object) -> dict[str, object]:
    record: dict[str, object] = {
        "name": "x",
        "status": "ok",
        "seconds": 1.5,
        "peak_mem_bytes": 10,
        "flops": None,
        "device": "cpu",
        "dtype": "float32",
        "torch": torch.__version__,
        "threads": 2,
    }
    record.update(overrides)
    return record


def test_default_selection_has_every_required_record_and_no_selftest() -> None:
    names = [r.name for r in select_records(None)]
    assert set(names) >= REQUIRED_NAMES
    assert not any(n.startswith("selftest_") for n in names)
    assert len(names) == len(set(names))
    assert [r.name for r in select_records("forward_640x512")] == [n for n in names if "forward_640x512" in n]
    # self-tests run only when asked for by name
    assert select_records("64x48") == []
    assert {r.name for r in select_records("selftest_dtu")} == {"selftest_dtu_eval"}
    assert {r.name for r in select_records("dtu_eval,fusion_1600")} == {"dtu_eval", "fusion_1600x1184"}
    assert len({r.name for r in RECORDS}) == len(RECORDS)


def test_dtu_like_batch_follows_the_batch_contract_and_sees_the_scene() -> None:
    batch = dtu_like_batch(48, 64, num_views=4, batch_size=2, seed=3)
    assert batch["images"].shape == (2, 4, 3, 48, 64) and batch["images"].dtype == torch.float32
    assert float(batch["images"].min()) >= 0.0 and float(batch["images"].max()) <= 1.0
    assert batch["intrinsics"].shape == (2, 4, 3, 3) and batch["extrinsics"].shape == (2, 4, 4, 4)
    assert batch["depth_min"].dtype == torch.float64 and batch["depth_min"].tolist() == [DTU_DEPTH_MIN] * 2
    assert batch["depth_max"].tolist() == [DTU_DEPTH_MAX] * 2
    assert batch["depth"].shape == (2, 48, 64) and bool(batch["mask"].all())
    assert float(batch["depth"].min()) > DTU_DEPTH_MIN and float(batch["depth"].max()) < DTU_DEPTH_MAX
    # the point SCENE_DISTANCE in front of the reference projects near the middle of every view
    e_ref = batch["extrinsics"][0, 0].double()
    centre_ref = -e_ref[:3, :3].T @ e_ref[:3, 3]
    target = centre_ref + SCENE_DISTANCE * e_ref[2, :3]
    for view in range(4):
        pix, depth = project(target[None], batch["intrinsics"][0, view], batch["extrinsics"][0, view])
        assert 0.2 * 64 < float(pix[0, 0]) < 0.8 * 64 and 0.2 * 48 < float(pix[0, 1]) < 0.8 * 48
        assert DTU_DEPTH_MIN < float(depth[0]) < DTU_DEPTH_MAX
    # sources are distinct cameras, a few centimetres from the reference
    rot, trans = batch["extrinsics"][0, :, :3, :3].double(), batch["extrinsics"][0, :, :3, 3].double()
    centres = -(rot.transpose(1, 2) @ trans.unsqueeze(-1)).squeeze(-1)
    baselines = (centres[1:] - centres[0]).norm(dim=1)
    assert bool(((baselines > 30) & (baselines < 200)).all())


def test_plane_depths_agree_between_views() -> None:
    batch = dtu_like_batch(60, 80, num_views=3)
    k, e = batch["intrinsics"][0], batch["extrinsics"][0]
    depths = plane_depths(k, e, 60, 80).double()
    # back-project reference pixels, project into view 1, compare with view 1's own depth there
    ys, xs = torch.meshgrid(torch.arange(20, 40), torch.arange(30, 50), indexing="ij")
    pix = torch.stack([xs.flatten(), ys.flatten(), torch.ones(400, dtype=torch.long)], 1).double()
    cam = torch.linalg.solve(k[0].double(), pix.T).T * depths[0][ys.flatten(), xs.flatten()].unsqueeze(1)
    world = (cam - e[0, :3, 3].double()) @ e[0, :3, :3].double()
    uv, z = project(world, k[1], e[1])
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= 79) & (uv[:, 1] >= 0) & (uv[:, 1] <= 59)
    assert int(inside.sum()) > 300
    nearest = depths[1][uv[inside, 1].round().long(), uv[inside, 0].round().long()]
    assert float(((nearest - z[inside]).abs() / z[inside]).max()) < 0.01
    assert nearest_sources(e, 2)[0] == [1, 2] or nearest_sources(e, 2)[0] == [2, 1]


def test_validate_record_names_every_problem() -> None:
    validate_record(ok_record())
    with pytest.raises(RecordError, match=r"fusion_x: missing 'torch'.*'threads' has type str"):
        validate_record(
            {**{k: v for k, v in ok_record(name="fusion_x").items() if k != "torch"}, "threads": "2"}
        )
    with pytest.raises(RecordError, match="seconds > 0"):
        validate_record(ok_record(seconds=0.0))
    with pytest.raises(RecordError, match="needs an 'error'"):
        validate_record(ok_record(status="failed", seconds=None))
    validate_record(ok_record(status="failed", seconds=None, error="boom"))


def test_write_records_is_atomic_and_leaves_no_temp_file(tmp_path: Path) -> None:
    out = tmp_path / "nested" / "results.json"
    write_records(out, [ok_record(name="a"), ok_record(name="b")])
    assert [r["name"] for r in read_records(out)] == ["a", "b"]
    before = out.read_text()
    with pytest.raises(RecordError):
        write_records(out, [ok_record(name="c"), {"name": "broken"}])
    assert out.read_text() == before
    assert sorted(p.name for p in out.parent.iterdir()) == ["results.json"]


def test_tiny_forward_record_counts_the_feature_extractor_flops_exactly() -> None:
    spec = ForwardSpec(24, 32, views=3, levels=3)
    record = run_forward(spec, RunOptions(repeat=1))
    assert record["seconds"] > 0 and record["peak_mem_bytes"] >= record["baseline_mem_bytes"] > 0
    # 9 conv3x3 layers 3-64-64-64-32-32-32-16-16-16: 2 FLOPs per MAC, every pixel of every level and view
    channels = [3, 64, 64, 64, 32, 32, 32, 16, 16, 16]
    per_pixel = 2 * 9 * sum(a * b for a, b in itertools.pairwise(channels))
    pixels = sum((24 >> i) * (32 >> i) for i in range(3)) * 3
    feature = record["per_stage"]["feature"]
    assert feature["flops"] == per_pixel * pixels
    assert record["flops"] > feature["flops"] and record["per_stage"]["rest"]["flops"] > 0
    assert record["flops_per_s"] == pytest.approx(record["flops"] / record["seconds"])


def test_cli_only_nomatch_writes_an_empty_list(tmp_path: Path) -> None:
    out = tmp_path / "results.json"
    completed = run_cli("--out", str(out), "--only", "nomatch")
    assert completed.returncode == 0, completed.stderr
    assert json.loads(out.read_text()) == []


def test_cli_runs_a_record_in_a_subprocess_and_writes_a_valid_entry(tmp_path: Path) -> None:
    out = tmp_path / "results.json"
    completed = run_cli("--out", str(out), "--only", "selftest_dtu_eval", "--threads", "1")
    assert completed.returncode == 0, completed.stderr
    (record,) = read_records(out)
    assert record["name"] == "selftest_dtu_eval" and record["status"] == "ok"
    assert record["threads"] == 1 and record["torch"] == torch.__version__ and record["device"] == "cpu"
    assert record["peak_mem_bytes"] > 0 and record["throughput_unit"] == "points/s"
    assert 0 < record["metrics"]["acc"] < 2 and 0 < record["metrics"]["comp"] < 2
    assert "selftest_dtu_eval" in completed.stdout


def test_a_failed_record_is_written_with_its_error_and_the_exit_status_is_1(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "results.json"

    def crash(record: Record, args: object) -> dict[str, object]:
        return cli.failed_entry(record, RunOptions(), "worker exited with status -9: Killed")

    monkeypatch.setattr(cli, "run_in_subprocess", crash)
    assert cli.main(["--out", str(out), "--only", "selftest_dtu_eval,selftest_fusion"]) == 1
    records = read_records(out)
    assert [r["name"] for r in records] == ["selftest_fusion_64x48", "selftest_dtu_eval"]
    assert all(r["status"] == "failed" and "Killed" in r["error"] and r["seconds"] is None for r in records)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the error raised without a CUDA device")
def test_worker_reports_a_missing_cuda_device_as_a_failed_record(tmp_path: Path) -> None:
    out = tmp_path / "record.json"
    args = cli.build_parser().parse_args(
        ["--worker", "selftest_dtu_eval", "--worker-out", str(out), "--device", "cuda"]
    )
    assert cli.worker_main(args) == 0
    record = json.loads(out.read_text())
    validate_record(record)
    assert record["status"] == "failed" and "torch.cuda.is_available() is False" in record["error"]


def test_merge_keeps_other_records_and_replaces_the_remeasured_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "results.json"
    write_records(
        out, [ok_record(name="forward_a", seconds=3.0), ok_record(name="selftest_dtu_eval", seconds=9.0)]
    )

    def measured(record: Record, args: object) -> dict[str, object]:
        return ok_record(name=record.name, seconds=0.25)

    monkeypatch.setattr(cli, "run_in_subprocess", measured)
    assert cli.main(["--out", str(out), "--only", "selftest_dtu_eval", "--merge"]) == 0
    assert [(r["name"], r["seconds"]) for r in read_records(out)] == [
        ("forward_a", 3.0),
        ("selftest_dtu_eval", 0.25),
    ]
    # without --merge the file holds only what this run measured
    assert cli.main(["--out", str(out), "--only", "selftest_dtu_eval"]) == 0
    assert [r["name"] for r in read_records(out)] == ["selftest_dtu_eval"]


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_tiny_forward_record_on_cuda_reports_cuda_peak_memory() -> None:
    record = run_forward(
        ForwardSpec(24, 32, views=3, levels=3, dtype="bfloat16", compare_to_float32=True),
        RunOptions(device="cuda"),
    )
    assert record["peak_mem_kind"] == "cuda" and record["peak_mem_bytes"] > 0
    assert record["seconds"] > 0 and record["flops"] > 0
    assert record["depth_dev_vs_fp32_mm_median"] >= 0.0


@pytest.mark.usefixtures("bf16_native")
def test_bf16_forward_record_uses_the_network_option_and_reports_its_deviation() -> None:
    """The 0.5 mm target on the running-statistics path. With batch statistics a random network's
    BatchNorm rescales near-constant channels to unit variance, which magnifies bf16 rounding (median
    0.64 mm here); a trained network deviates by ~0.1 mm either way (bench/README.md)."""
    spec = ForwardSpec(
        24,
        32,
        views=3,
        levels=3,
        dtype="bfloat16",
        compare_to_float32=True,
        net_overrides=("model.test_batchnorm=running",),
    )
    record = run_forward(spec, RunOptions(repeat=1))
    assert record["inference_dtype"] == "bfloat16" and record["memory_format"] == "channels_last"
    # bf16 really ran (the depth moved), and stayed within the 0.5 mm target of the issue
    assert record["depth_dev_vs_fp32_mm_max"] > 0
    assert record["depth_dev_vs_fp32_mm_median"] < 0.5
    assert record["per_stage"]["feature"]["flops"] > 0


def test_forward_record_applies_network_overrides() -> None:
    spec = ForwardSpec(
        24, 32, views=3, levels=3, net_overrides=("model.net.execution.memory_format=contiguous",)
    )
    record = run_forward(spec, RunOptions(repeat=1))
    assert record["memory_format"] == "contiguous"
    assert record["net_overrides"] == ["model.net.execution.memory_format=contiguous"]
    assert "model.net.execution.memory_format=contiguous" in record["network"]


@pytest.mark.usefixtures("bf16_native")
def test_machine_gemm_record_counts_the_matmul_flops() -> None:
    record = run_gemm_peak(GemmSpec(size=64), RunOptions(repeat=1))
    assert set(record["variants"]) == {"float32", "bfloat16"}
    for variant in record["variants"].values():
        assert variant["flops"] == 2 * 64**3 and variant["flops_per_s"] > 0
    assert record["flops_per_s"] == record["variants"]["float32"]["flops_per_s"]


def test_forward_record_normalises_as_the_test_step() -> None:
    """The default model is benchmarked with batch-statistics BatchNorm, as its test step runs;
    ``model.test_batchnorm=running`` measures the running-statistics path instead."""
    spec = ForwardSpec(24, 32, views=3, levels=3)
    assert run_forward(spec, RunOptions(repeat=1))["batchnorm"] == "batch"
    running = ForwardSpec(24, 32, views=3, levels=3, net_overrides=("model.test_batchnorm=running",))
    assert run_forward(running, RunOptions(repeat=1))["batchnorm"] == "running"


@pytest.mark.usefixtures("bf16_emulated")
def test_bf16_work_is_skipped_with_its_reason_where_bf16_is_emulated(tmp_path: Path) -> None:
    # a bf16 record: written as skipped, with the reason and no numbers
    out = tmp_path / "record.json"
    args = cli.build_parser().parse_args(
        ["--worker", "selftest_forward_64x48_v3_l3_default_bf16", "--worker-out", str(out)]
    )
    assert cli.worker_main(args) == 0
    record = json.loads(out.read_text())
    validate_record(record)
    assert record["status"] == "skipped" and "error" not in record
    assert record["skipped"].startswith("bf16 emulated on this CPU") and "avx512_bf16" in record["skipped"]
    assert record["seconds"] is None and record["dtype"] == "bfloat16"
    # records with bf16 variants: those are skipped, the float32 ones measured
    gemm = run_gemm_peak(GemmSpec(size=64), RunOptions())
    assert gemm["variants"]["bfloat16"] == {"skipped": precision.bf16_emulation("cpu")}
    assert gemm["variants"]["float32"]["flops"] == 2 * 64**3 and gemm["dtype"] == "float32"
    feature = run_feature_variants(ForwardSpec(24, 32, views=3, levels=3), RunOptions())
    skipped = {name for name, v in feature["variants"].items() if "skipped" in v}
    assert skipped == {"bf16_autocast_nchw", "bf16_autocast_channels_last", "network_bf16"}
    assert feature["variants"]["network_fp32"]["flops"] > 0 and feature["peak_mem_bytes"] > 0
    with pytest.raises(precision.RecordSkipped, match="bf16 emulated"):
        run_forward(ForwardSpec(24, 32, views=3, levels=3, dtype="bfloat16"), RunOptions())


def test_the_onednn_isa_cap_makes_the_cli_skip_bf16_and_say_why(tmp_path: Path) -> None:
    """ONEDNN_MAX_CPU_ISA=AVX2 (honoured by mscvp_lit.machine.hardware and by oneDNN itself) emulates bf16 on any CPU."""
    out = tmp_path / "results.json"
    completed = run_cli(
        "--out", str(out), "--only", "selftest_forward_64x48_v3_l3_default_bf16,selftest_machine_gemm",
        "--threads", "1", env={"ONEDNN_MAX_CPU_ISA": "AVX2"},
    )  # fmt: skip
    assert completed.returncode == 0, completed.stderr
    gemm, forward = read_records(out)
    # the cap is named where it is what emulates bf16; a CPU without bf16 instructions names its flags
    why = (
        "ONEDNN_MAX_CPU_ISA=AVX2"
        if precision.hardware.cpu_has_native_bf16(onednn_isa="")
        else "/proc/cpuinfo"
    )
    assert forward["status"] == "skipped" and why in forward["skipped"]
    assert gemm["status"] == "ok" and gemm["variants"]["bfloat16"]["skipped"] == forward["skipped"]
    assert f"{forward['name']}: skipped: {forward['skipped']}" in completed.stdout
    assert f"{gemm['name']}: variant(s) bfloat16 skipped:" in completed.stdout


def test_skipped_records_and_variants_need_their_reason() -> None:
    skipped = ok_record(status="skipped", seconds=None, skipped="bf16 emulated on this CPU (x)")
    validate_record(skipped)
    with pytest.raises(RecordError, match="needs the reason"):
        validate_record(ok_record(status="skipped", seconds=None))
    with pytest.raises(RecordError, match="seconds null"):
        validate_record({**skipped, "seconds": 2.0})
    with pytest.raises(RecordError, match="variant 'bf16' needs the reason"):
        validate_record(ok_record(variants={"fp32": {"seconds": 1.0}, "bf16": {"skipped": ""}}))
    table = format_table([skipped, ok_record(name="y", variants={"bf16": {"skipped": "why"}})])
    assert "x: skipped: bf16 emulated on this CPU (x)" in table
    assert "y: variant(s) bf16 skipped: why" in table


def test_stage_timer_gives_each_region_its_exclusive_time(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = iter(float(t) for t in (0, 1, 4, 10))  # outer opens, inner opens, inner closes, outer closes
    monkeypatch.setattr(stages.time, "perf_counter", lambda: next(clock))
    timer = stages.StageTimer()
    with timer.region("outer"):
        timer.level = 2
        with timer.region("inner"):
            pass
        timer.level = None
    assert timer.totals == {"inner": 3.0, "outer": 7.0}
    assert timer.by_level == {2: {"inner": 3.0}} and set(timer.cpu_by_level[2]) == {"inner"}


def test_reconstruct_record_times_the_app_test_path_and_profiles_every_stage() -> None:
    record = run_reconstruct_view(ReconstructSpec(48, 64, fused_views=4), RunOptions(profile=True))
    # the own-photos settings of data=mvsnet_folder, the test step's BatchNorm and levels, 5 views per sample
    assert record["epipolar_pixel_interval"] == 0.5 and record["fusion_preset"] == "photos"
    assert record["fusion_settings"]["conf_threshold"] == 0.6
    assert record["views"] == 5 and record["levels"] == 3 and record["batchnorm"] == "batch"
    assert record["sources_per_view"] == 3 and record["points"] > 0
    network, fusion = record["per_stage"]["network"], record["per_stage"]["fusion_share"]
    assert record["seconds"] == pytest.approx(network["seconds"] + fusion["seconds"])
    assert fusion["fusion_seconds"] == pytest.approx(4 * fusion["seconds"])
    assert record["flops"] == network["flops"] > 0
    profile = record["profile"]
    assert list(profile["stages"]) == [*stages.NETWORK_STAGES, "fusion"]
    assert sum(s["share"] for s in profile["stages"].values()) == pytest.approx(1.0)
    assert sum(s["seconds"] for s in profile["stages"].values()) == pytest.approx(profile["seconds"])
    # every stage boundary was reached: a wrapper that is never called would leave its stage at 0
    assert all(s["seconds"] > 0 for s in profile["stages"].values())
    levels = [level["seconds"] for level in profile["levels"]]
    assert len(levels) == 3 and "auf" in levels[1] and "auf" not in levels[0] and "features" not in levels[0]
    assert profile["top_ops"] and all(op["self_seconds"] >= 0 for op in profile["top_ops"])
    assert "| **total** |" in format_profile(record)


def test_timed_stages_leave_the_network_as_it_was() -> None:
    from bench.compose import build_net
    from bench.forward import pyramid_network

    net = pyramid_network(build_net("mscvp")[0]).eval()
    batch = dtu_like_batch(24, 32, num_views=3)
    args = (batch["images"], batch["intrinsics"], batch["extrinsics"], batch["depth_min"], batch["depth_max"])
    with torch.no_grad():
        before = net(*args)["depth"]
        timer = stages.StageTimer()
        with stages.timed_stages(net, timer):
            timed = net(*args)["depth"]
    assert torch.equal(before, timed) and timer.totals["unets"] > 0
    patched = ("extract_features", "_stage", "projection", "sample", "cost", "regularize", "forward")
    owners = [net, net.warping, net._executor, net.cost_volume, *net.modules()]
    assert not any(name in vars(owner) for owner in owners for name in patched)
