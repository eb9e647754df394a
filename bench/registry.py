"""The named benchmark records.

Names encode the workload: ``forward_<W>x<H>_v<views>_l<levels>_<mode>[_<dtype>]``,
``train_step_<W>x<H>_v<views>_b<batch>``. Records whose name starts with ``selftest_`` are tiny
versions of the real ones for the test suite; they run only when ``--only`` names them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bench.compose import WITHOUT_FEATURE_CACHE
from bench.forward import ForwardSpec, RunOptions, run_feature_variants, run_forward
from bench.loader import LoaderSpec, run_loader
from bench.machine import GemmSpec, run_gemm_peak
from bench.pointclouds import EvalSpec, FusionSpec, run_dtu_eval, run_fusion
from bench.reconstruct import MVSNET_FOLDER, ReconstructSpec, run_reconstruct_view
from bench.train import TrainSpec, run_train_step

SELFTEST_PREFIX = "selftest_"


@dataclass(frozen=True)
class Record:
    """A named benchmark: ``run(options) -> record fields``; ``dtype`` is what its record reports."""

    name: str
    run: Callable[[RunOptions], dict[str, Any]]
    dtype: str = "float32"

    @property
    def selftest(self) -> bool:
        return self.name.startswith(SELFTEST_PREFIX)


def _forward(name: str, spec: ForwardSpec) -> Record:
    return Record(name, lambda options: run_forward(spec, options), spec.dtype)


def _train(name: str, spec: TrainSpec) -> Record:
    return Record(name, lambda options: run_train_step(spec, options), spec.dtype)


RECORDS: tuple[Record, ...] = (
    # the machine's dense-matmul FLOP/s: the reference the convolution-bound records are read against
    Record("machine_gemm_peak", lambda options: run_gemm_peak(GemmSpec(), options)),
    _forward("forward_320x256_v5_l3_default", ForwardSpec(256, 320, views=5, levels=3)),
    _forward("forward_640x512_v5_l4_default", ForwardSpec(512, 640, views=5, levels=4)),
    _forward("forward_640x512_v5_l4_faithful", ForwardSpec(512, 640, views=5, levels=4, mode="faithful")),
    _forward("forward_640x512_v5_l4_cvp", ForwardSpec(512, 640, views=5, levels=4, mode="cvp")),
    # the default model with NCHW / NCDHW activations: what channels-last (the CPU default) gains
    _forward(
        "forward_640x512_v5_l4_default_contiguous",
        ForwardSpec(
            512, 640, views=5, levels=4, net_overrides=("model.net.execution.memory_format=contiguous",)
        ),
    ),
    # channels-last forced: the CPU default already, on CUDA it shows whether NDHWC helps there
    _forward(
        "forward_640x512_v5_l4_default_channels_last",
        ForwardSpec(
            512, 640, views=5, levels=4, net_overrides=("model.net.execution.memory_format=channels_last",)
        ),
    ),
    _forward(
        "forward_640x512_v5_l4_default_bf16",
        ForwardSpec(512, 640, views=5, levels=4, dtype="bfloat16", compare_to_float32=True),
    ),
    # no warm-up and no separate feature-stage run at DTU size (the stage split is in the 640x512 records)
    _forward(
        "forward_1600x1184_v5_l6_default",
        ForwardSpec(1184, 1600, views=5, levels=6, warmup=False, per_stage=False),
    ),
    Record(
        "feature_640x512_v5_l4",
        lambda options: run_feature_variants(ForwardSpec(512, 640, views=5, levels=4), options),
    ),
    _train("train_step_320x256_v3_b2", TrainSpec(256, 320, views=3, batch_size=2)),
    Record("loader_dtu_320x256", lambda options: run_loader(LoaderSpec(256, 320, workers=2), options)),
    Record(
        "fusion_1600x1184", lambda options: run_fusion(FusionSpec(1184, 1600, views=6, sources=5), options)
    ),
    Record("dtu_eval", lambda options: run_dtu_eval(EvalSpec(3_000_000, 2_500_000), options), "float64"),
    # the own-photos path (data=mvsnet_folder): one view's depth map and its share of fusion
    Record(
        "reconstruct_view_384x256",
        lambda options: run_reconstruct_view(ReconstructSpec(256, 384), options),
    ),
    # the same without the feature cache, to show what it saves in one run on one machine
    Record(
        "reconstruct_view_384x256_no_feature_cache",
        lambda options: run_reconstruct_view(
            ReconstructSpec(256, 384, overrides=(*MVSNET_FOLDER, *WITHOUT_FEATURE_CACHE)), options
        ),
    ),
    # as python -m mscvp_lit.reconstruct runs the packaged weights on ~255-row photos: 4 levels
    Record(
        "reconstruct_view_384x256_4_levels",
        lambda options: run_reconstruct_view(
            ReconstructSpec(256, 384, overrides=(*MVSNET_FOLDER, "model.test_num_levels=4")), options
        ),
    ),
    # tiny versions for the test suite
    Record("selftest_machine_gemm_peak", lambda options: run_gemm_peak(GemmSpec(size=64), options)),
    _forward("selftest_forward_64x48_v3_l3_default", ForwardSpec(48, 64, views=3, levels=3)),
    _forward(
        "selftest_forward_64x48_v3_l3_default_bf16",
        ForwardSpec(48, 64, views=3, levels=3, dtype="bfloat16", compare_to_float32=True),
    ),
    Record(
        "selftest_feature_64x48_v3_l3",
        lambda options: run_feature_variants(ForwardSpec(48, 64, views=3, levels=3), options),
    ),
    _train("selftest_train_step_64x48_v3_b1", TrainSpec(48, 64, views=3, batch_size=1)),
    Record(
        "selftest_fusion_64x48", lambda options: run_fusion(FusionSpec(48, 64, views=4, sources=3), options)
    ),
    Record("selftest_dtu_eval", lambda options: run_dtu_eval(EvalSpec(20_000, 20_000), options), "float64"),
    Record(
        "selftest_reconstruct_view_64x48",
        lambda options: run_reconstruct_view(ReconstructSpec(48, 64, fused_views=4), options),
    ),
)


def find_record(name: str) -> Record:
    for record in RECORDS:
        if record.name == name:
            return record
    raise KeyError(f"no benchmark record named {name!r}; known: {[r.name for r in RECORDS]}")


def select_records(only: str | None) -> list[Record]:
    """The records to run: all regular ones, or those whose name contains ``only``.

    ``only`` may list several comma-separated texts (a record matching any of them is selected).
    ``selftest_`` records are selected only by a text that itself contains "selftest".
    """
    if only is None:
        return [r for r in RECORDS if not r.selftest]
    texts = [t for t in only.split(",") if t]
    return [r for r in RECORDS if any(t in r.name and (not r.selftest or "selftest" in t) for t in texts)]
