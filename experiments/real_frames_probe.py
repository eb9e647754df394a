"""Step-by-step training probe for "Learning on real hand-held frames" (experiments/README.md).

Trains the model of the composed app config (``data=blendedmvs`` on a hold-out split root, any
overrides) with plain Adam steps, so that every step's loss terms, gradient norm, the normalised
entropy of every stage's distribution and the width of every stage's band can be logged, and
validates every ``--val-every`` steps as the app validates (``MVSModule.evaluate``) and with running
BatchNorm statistics. ``ablate`` runs the source-view ablation of ``python -m mscvp_lit.diagnose
sources`` (true sources, another frame's source images with the right cameras, no parallax) on the
weights ``train`` saved; for a checkpoint of the app use ``python -m mscvp_lit.diagnose sources``.

    python -m mscvp_lit.data.holdout ../shared/data/hololens_mini /tmp/holo_split --scan hololens000 \\
        --val-first 60 --gap 4
    python experiments/real_frames_probe.py train --out /tmp/runs/after.jsonl --steps 300
    python experiments/real_frames_probe.py ablate --ckpt /tmp/runs/after.pt

Extra arguments are Hydra overrides of the app config (e.g. ``model/loss=paper
model.loss.focal_gamma=50``; data=blendedmvs trains with its default, ``model/loss=scale_free``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import hydra
import lightning as L
import torch
from hydra import compose, initialize_config_dir
from torch.utils.data import default_collate

import mscvp_lit  # noqa: F401  (registers the app's config schema)
from mscvp_lit.config.compose import config_dir
from mscvp_lit.diagnose.sources import format_table, run_ablation
from mscvp_lit.diagnose.stages import stage_statistics
from mscvp_lit.evaluation.depth_metrics import DepthMetrics

THRESHOLDS = (100.0, 250.0, 500.0)


def build(args: argparse.Namespace) -> tuple[Any, Any]:
    overrides = [
        "data=blendedmvs",
        f"data.root={args.root}",
        f"data.train_resize={args.size}",
        "data.num_workers=0",
        "data.batch_size=1",
        "data.persistent_workers=false",
        "data.pin_memory=false",
        *args.overrides,
    ]
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        cfg = compose("main", overrides=overrides)
    L.seed_everything(args.seed, workers=True)
    data = hydra.utils.instantiate(cfg.data)
    data.setup("fit")
    return data, hydra.utils.instantiate(cfg.model)


def validate(module: Any, dataset: Any) -> dict[str, float]:
    """Metrics as the app's validation computes them (``module.evaluate``: the configured BatchNorm
    mode, batch statistics by default), and ``running_bn_mae`` with running statistics."""
    evaluated, running = DepthMetrics(THRESHOLDS), DepthMetrics(THRESHOLDS)
    module.eval()
    with torch.no_grad():
        for index in range(len(dataset)):
            batch = default_collate([dataset[index]])
            evaluated.update(module.evaluate(batch)["depth"], batch["depth"], batch["mask"])
            running.update(module(batch)["depth"], batch["depth"], batch["mask"])
    module.train()
    result = {k: float(v) for k, v in evaluated.compute().items()}
    result["running_bn_mae"] = float(running.compute()["mae"])
    return result


def stage_record(output: Any, batch: Any) -> dict[str, list[float]]:
    """Normalised entropy (1 = uniform) and mean band width of every stage (``mscvp_lit.diagnose``)."""
    stats = stage_statistics(output["levels"], batch["depth_min"], batch["depth_max"])
    return {"entropy": [round(s.entropy, 3) for s in stats], "band": [round(s.band, 1) for s in stats]}


def train(args: argparse.Namespace) -> None:
    torch.set_num_threads(args.threads)
    data, module = build(args)
    if args.init:  # starting weights: a Lightning checkpoint (as init_from=) or a .pt this probe saved
        state = torch.load(args.init, map_location="cpu", weights_only=True)
        module.load_state_dict(state.get("state_dict", state))
    optimisation = module.configure_optimizers()
    optimizer = optimisation["optimizer"] if isinstance(optimisation, dict) else optimisation
    scheduler = optimisation["lr_scheduler"]["scheduler"] if isinstance(optimisation, dict) else None
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w") as log:

        def emit(record: dict[str, Any]) -> None:
            log.write(json.dumps(record) + "\n")
            log.flush()
            print(record, flush=True)

        emit({"step": 0, "val": True, **validate(module, data.val_dataset)})
        step, start = 0, time.time()
        while step < args.steps:
            for batch in data.train_dataloader():
                output = module(batch)
                terms = module.loss_fn(output, batch["depth"], batch["mask"])
                record: dict[str, Any] = {"step": step, **{k: float(v.detach()) for k, v in terms.items()}}
                step += 1
                if not torch.isfinite(terms["total"]):
                    emit({**record, "nonfinite": True})
                    continue
                optimizer.zero_grad(set_to_none=True)
                terms["total"].backward()
                record["grad_norm"] = float(torch.nn.utils.clip_grad_norm_(module.parameters(), math.inf))
                optimizer.step()
                if step % args.log_every == 0 or step == 1:
                    emit({**record, **stage_record(output, batch), "t": round(time.time() - start, 1)})
                if step % args.val_every == 0:
                    emit({"step": step, "val": True, **validate(module, data.val_dataset)})
                if step >= args.steps:
                    break
            if scheduler is not None:
                scheduler.step()  # per epoch, as the app's scheduler interval
    torch.save(module.state_dict(), out.with_suffix(".pt"))


def ablate(args: argparse.Namespace) -> None:
    """``mscvp_lit.diagnose.sources`` on the weights ``train`` saved (a .pt state dict)."""
    torch.set_num_threads(args.threads)
    data, module = build(args)
    module.load_state_dict(torch.load(args.ckpt))
    module.eval()
    result = run_ablation(module.evaluate, data.val_dataset)
    print(format_table(result, unit="mm"))
    if args.json:
        Path(args.json).write_text(json.dumps(result.to_dict(), indent=2) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("command", choices=("train", "ablate"))
    parser.add_argument(
        "--root", default="/tmp/holo_split", help="hold-out split root (mscvp_lit.data.holdout)"
    )
    parser.add_argument("--size", default="[128,192]", help="data.train_resize (validation follows it)")
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--val-every", type=int, default=100)
    parser.add_argument("--log-every", type=int, default=10)
    parser.add_argument(
        "--out", default="/tmp/runs/probe.jsonl", help="train: JSON-lines log (+ .pt weights)"
    )
    parser.add_argument("--ckpt", help="ablate: weights saved by train")
    parser.add_argument("--json", help="ablate: also write the result here")
    parser.add_argument(
        "--init",
        help="train: start from these weights (a Lightning checkpoint or a .pt of train), new optimiser",
    )
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of the app config")
    args = parser.parse_intermixed_args()
    train(args) if args.command == "train" else ablate(args)


if __name__ == "__main__":
    main()
