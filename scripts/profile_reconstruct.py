"""Per-stage profile of the own-photos path per view, with any Hydra overrides of the app's config.

``python scripts/profile_reconstruct.py --threads 2 -- model.net.execution.inference_dtype=bfloat16``
prints the Markdown tables of ``python -m bench --only reconstruct_view --profile`` (bench/README.md,
"The own-photos path per view") for the config ``data=mvsnet_folder`` plus the overrides, in this
process (no record file is written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench/ lives in the checkout root

from bench.forward import RunOptions
from bench.reconstruct import ReconstructSpec, run_reconstruct_view
from bench.report import format_profile


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--height", type=int, default=256)
    parser.add_argument("--width", type=int, default=384)
    parser.add_argument("--threads", type=int, default=None, help="torch.set_num_threads")
    parser.add_argument("--repeat", type=int, default=3, help="timed and profiled runs")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides after data=mvsnet_folder")
    args = parser.parse_args(argv)
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    spec = ReconstructSpec(args.height, args.width, overrides=("data=mvsnet_folder", *args.overrides))
    record = run_reconstruct_view(spec, RunOptions(repeat=args.repeat, profile=True))
    print(
        f"{record['network']}: {record['seconds']:.3f} s per view ({record['cpu_seconds']:.3f} CPU s), "
        f"{torch.get_num_threads()} thread(s), runs {[round(s, 3) for s in record['seconds_runs']]}"
    )
    print(format_profile(record))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
