"""How far the faithful networks drift from the official fixtures across CPU kernels, threads and layouts.

The fixtures hold the official code's outputs from one CPU (Intel, 1 thread). Another CPU, thread count
or memory layout changes only the order of floating-point operations, and so do the tolerances the
fixture tests (tests/test_compat.py) need. This script measures that drift, one configuration per
subprocess (kernel choices are read from the environment when torch starts):

    python scripts/fixture_spread.py --fixtures ../shared/fixtures/official --out spread.json

Configurations: threads 1 / 2, memory format channels-last / contiguous, and the instruction sets the
CPU kernels may use: ``native`` (what the CPU offers), ``avx2`` (ATen, oneDNN and MKL capped at AVX2,
i.e. the kernels an AVX2-only CPU such as AMD Zen 2/3 gets; on a CPU without AVX-512 ``native`` and
``avx2`` coincide). Each record holds, per fixture, the largest deviation of every compared quantity.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

ISA_ENVIRONMENTS: dict[str, dict[str, str]] = {
    "native": {},
    "avx2": {"ATEN_CPU_CAPABILITY": "avx2", "ONEDNN_MAX_CPU_ISA": "AVX2", "MKL_ENABLE_INSTRUCTIONS": "AVX2"},
}
FIXTURE_NAMES = ("cvp_mvsnet_test", "mscvp_mvsnet_test", "cvp_mvsnet_train", "mscvp_mvsnet_train")
# gradients that are exactly zero in exact arithmetic (softmax over depth is shift-invariant)
ZERO_GRADIENTS = {"cost_reg_refine.prob0.bias"}


def _quantiles(diff: Any) -> dict[str, float]:
    import torch

    flat = diff.flatten().double()
    return {
        "max": flat.max().item(),
        "q999": torch.quantile(flat, 0.999).item() if flat.numel() <= 2**24 else float("nan"),
        "frac_over_1e-4": (flat > 1e-4).double().mean().item(),
        "frac_over_1e-3": (flat > 1e-3).double().mean().item(),
    }


def measure_one(fixtures: Path, memory_format: str) -> dict[str, Any]:
    """Deviation of every compared output from the fixtures in this process's configuration."""
    import dataclasses

    import torch

    from mscvp_lit.compat import OfficialModel, official_loss

    record: dict[str, Any] = {}
    for name in FIXTURE_NAMES:
        fixture = torch.load(fixtures / f"{name}.pt", weights_only=True)
        weights = torch.load(fixtures / fixture["state_dict_file"], weights_only=True)["state_dict"]
        args = fixture["args"]
        model = OfficialModel(fixture["variant"], args["nsrc"], args["nscale"], args["mode"])
        model.load_state_dict(weights)
        model.net.execution = dataclasses.replace(model.net.execution, memory_format=memory_format)
        train = args["mode"] == "train"
        model.train(train)
        with torch.set_grad_enabled(train):
            outputs = model(**fixture["inputs"])
        ref = fixture["outputs"]
        out: dict[str, Any] = {
            "depth_max_abs_mm": max(
                (a - b).abs().max().item() for a, b in zip(outputs["depth_est_list"], ref["depth_est_list"])
            )
        }
        if "prob_confidence" in ref:
            out["prob_confidence"] = _quantiles((outputs["prob_confidence"] - ref["prob_confidence"]).abs())
        for key in ("confidences", "cost_volumn"):
            if key in ref:
                out[key] = _quantiles((outputs[key][0] - ref[key][0]).abs())
        if "depth_index" in ref:
            out["depth_index_max_abs_mm"] = (outputs["depth_index"] - ref["depth_index"]).abs().max().item()
        if "depth_index_first" in ref:
            first = outputs["depth_index"][:, 0] - ref["depth_index_first"]
            out["depth_index_first_max_abs_mm"] = first.abs().max().item()
        if train:
            loss = official_loss(fixture["variant"], outputs, fixture["depth_gt_list"])
            out["loss_rel"] = abs(loss.item() / fixture["loss"].item() - 1.0)
            loss.backward()
            grads, expected = model.official_grads(), fixture["grads"]
            keys = [k for k in expected if k not in ZERO_GRADIENTS]
            num = sum(((grads[k] - expected[k]) ** 2).sum() for k in keys)
            den = sum((expected[k] ** 2).sum() for k in keys)
            out["grad_rel_l2_all"] = (num / den).sqrt().item()
            worst = max(keys, key=lambda k: ((grads[k] - expected[k]).norm() / expected[k].norm()).item())
            out["grad_worst_tensor"] = worst
            out["grad_rel_l2_worst"] = (
                (grads[worst] - expected[worst]).norm() / expected[worst].norm()
            ).item()
            out["zero_grad_max_abs"] = max(grads[k].abs().max().item() for k in ZERO_GRADIENTS if k in grads)
            state = model.official_state_dict()
            out["bn_buffer_max_abs"] = max(
                (state[k] - v).abs().max().item()
                for k, v in fixture["bn_buffers_after_forward"].items()
                if not k.endswith("num_batches_tracked")
            )
        record[name] = out
    return record


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fixtures", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--child", nargs=2, metavar=("THREADS", "MEMORY_FORMAT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        import torch

        torch.set_num_threads(int(args.child[0]))
        record = measure_one(args.fixtures, args.child[1])
        record["kernels"] = torch.backends.cpu.get_cpu_capability()
        args.out.write_text(json.dumps(record))
        return 0

    results = []
    for isa, extra in ISA_ENVIRONMENTS.items():
        for threads in (1, 2):
            for memory_format in ("channels_last", "contiguous"):
                child_out = args.out.with_suffix(f".{isa}.{threads}.{memory_format}.json")
                env = {**os.environ, **extra}
                cmd = [sys.executable, __file__, "--fixtures", str(args.fixtures), "--out", str(child_out)]
                subprocess.run([*cmd, "--child", str(threads), memory_format], env=env, check=True)
                record = json.loads(child_out.read_text())
                child_out.unlink()
                results.append({"isa": isa, "threads": threads, "memory_format": memory_format, **record})
                print(f"{isa} threads={threads} {memory_format}: done", file=sys.stderr)
    args.out.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
