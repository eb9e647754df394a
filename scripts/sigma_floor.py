"""When does the unimodal target's floor (``model.loss.min_sigma_intervals``) bind in a DTU-range run?

Runs the app with the given overrides (default: the main job, the paper's recipe on the built-in scenes,
whose depth range is DTU's 425-1065 mm) and records, at every training step, the share of the AUF
level's pixels where one hypothesis interval exceeds the AUF spread ``alpha_c (1 - f) + beta_c``
(so that the floor sets the target), with the median spread and spacing. Writes one JSON line per
step to ``--out`` and prints a summary per block of steps.

    python scripts/sigma_floor.py --out sigma_floor.jsonl -- hydra.run.dir=/tmp/runs/sigma_floor
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

from mscvp_lit.losses.recipes import PaperLoss


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, required=True, help="JSON lines, one per training step")
    parser.add_argument("--block", type=int, default=25, help="steps per printed summary line")
    parser.add_argument("overrides", nargs="*", help="app overrides (after --)")
    args = parser.parse_args()
    records: list[dict[str, float]] = []
    original = PaperLoss.target_spread

    def recording_spread(self: PaperLoss, level, hypotheses):  # type: ignore[no-untyped-def]
        if torch.is_grad_enabled() and hypotheses.shape[1] > 1:  # training steps only
            auf = level["auf_sigma"].detach().clamp_min(self.min_sigma)
            spacing = (hypotheses[:, 1:] - hypotheses[:, :-1]).detach().abs().mean(dim=1)
            records.append(
                {
                    "step": len(records),
                    "floor_binds": float((self.min_sigma_intervals * spacing > auf).float().mean()),
                    "median_auf_sigma_mm": float(auf.median()),
                    "median_spacing_mm": float(spacing.median()),
                }
            )
        return original(self, level, hypotheses)

    PaperLoss.target_spread = recording_spread  # type: ignore[method-assign]
    from mscvp_lit.app.main import main as app_main

    sys.argv = ["mscvp_lit", *args.overrides]
    try:
        app_main()
    except SystemExit as stop:
        if stop.code not in (0, None):
            raise
    finally:
        args.out.write_text("".join(json.dumps(r) + "\n" for r in records))
    for start in range(0, len(records), args.block):
        block = records[start : start + args.block]
        share = sum(r["floor_binds"] for r in block) / len(block)
        sigma = sorted(r["median_auf_sigma_mm"] for r in block)[len(block) // 2]
        spacing = sorted(r["median_spacing_mm"] for r in block)[len(block) // 2]
        print(
            f"steps {start}-{start + len(block) - 1}: floor binds at {100 * share:.1f} % of pixels; "
            f"median AUF spread {sigma:.2f} mm, median spacing {spacing:.2f} mm"
        )


if __name__ == "__main__":
    main()
