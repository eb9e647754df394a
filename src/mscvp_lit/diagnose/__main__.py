"""``python -m mscvp_lit.diagnose sources --ckpt RUN/checkpoints/last.ckpt data=... [overrides]``.

Prints the source-view ablation of a trained network (``mscvp_lit.diagnose.sources``): validation MAE
with the true sources, another frame's source images (right cameras) and no parallax, per stage, with
every stage's entropy and band width; ``--json PATH`` writes the same as JSON. The model and data come
from the app's config: the run's own overrides (``RUN/.hydra/overrides.yaml``, next to
``RUN/checkpoints``) and then the command line's.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

import torch
import yaml
from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from lightning.fabric.utilities.apply_func import move_data_to_device
from omegaconf import DictConfig

import mscvp_lit  # noqa: F401  (registers the app's config schema)
from mscvp_lit.checkpoints import load_initial_weights, read_checkpoint
from mscvp_lit.config.compose import config_dir, instantiate_node
from mscvp_lit.diagnose.sources import format_table, run_ablation
from mscvp_lit.errors import CheckpointError, ConfigError
from mscvp_lit.types import MVSBatch, NetworkOutput

SPLITS = ("val", "test")


def run_overrides(ckpt: Path) -> list[str]:
    """The Hydra overrides of the run that wrote ``ckpt`` (``RUN/checkpoints/x.ckpt``), if recorded."""
    recorded = ckpt.resolve().parent.parent / ".hydra" / "overrides.yaml"
    if not recorded.is_file():
        return []
    overrides = yaml.safe_load(recorded.read_text()) or []
    if not isinstance(overrides, list):
        raise ConfigError(f"{recorded} is not a list of overrides")
    # the run's training flags do not matter here; hydra.* keys are not part of the job config
    return [
        str(o) for o in overrides if not str(o).lstrip("+~").startswith(("hydra.", "ckpt_path", "init_from"))
    ]


def compose_config(overrides: list[str]) -> DictConfig:
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        return compose("main", overrides=overrides)


def evaluate_on(
    module: torch.nn.Module, device: torch.device, num_levels: int | None = None
) -> Callable[[MVSBatch], NetworkOutput]:
    """``module.evaluate`` run on ``device`` with ``num_levels`` pyramid levels (None: the training
    count, as validation runs): the batch moves there, the output comes back to the CPU."""
    module.to(device)

    def evaluate(batch: MVSBatch) -> NetworkOutput:
        output = module.evaluate(move_data_to_device(batch, device), num_levels)  # type: ignore[operator]
        return move_data_to_device(output, torch.device("cpu"))

    return evaluate


def sources_command(args: argparse.Namespace) -> int:
    torch.set_num_threads(args.threads)
    try:
        device = torch.device(args.device)
    except RuntimeError as err:
        raise ConfigError(f"--device {args.device}: not a torch device (cpu, cuda, cuda:1, ...)") from err
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"--device {args.device}: torch sees no CUDA device")
    ckpt = Path(args.ckpt) if args.ckpt else None
    if ckpt is None and not args.untrained:
        raise ConfigError("give --ckpt RUN/checkpoints/last.ckpt (or --untrained for a fresh network)")
    if ckpt is not None:
        read_checkpoint(ckpt)  # a missing or broken file is reported before anything is built
    overrides = ([] if ckpt is None or args.ignore_run_overrides else run_overrides(ckpt)) + args.overrides
    cfg = compose_config(overrides)
    torch.manual_seed(int(cfg.seed))
    data = instantiate_node(cfg, "data")
    module = instantiate_node(cfg, "model")
    if ckpt is not None:
        load_initial_weights(module, ckpt, strict=True)
    module.eval()
    data.setup("fit" if args.split == "val" else "test")
    dataset = getattr(data, f"{args.split}_dataset")
    if dataset is None or len(dataset) == 0:
        raise ConfigError(f"the {args.split} split of data={cfg.data._target_} is empty")
    plan_levels = len(getattr(getattr(module, "net", None), "plan", ()))
    if args.levels is not None and args.levels < max(plan_levels, 1):
        raise ConfigError(f"--levels {args.levels}: the network's plan needs at least {plan_levels} levels")
    result = run_ablation(evaluate_on(module, device, args.levels), dataset, args.max_samples)
    levels = f", {args.levels} levels" if args.levels is not None else ""
    print(f"source-view ablation, {args.split} split{levels}, {ckpt or 'untrained network'}")
    print(format_table(result, unit=str(cfg.model.get("unit", ""))))
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {
            "ckpt": str(ckpt) if ckpt else None,
            "split": args.split,
            "levels": args.levels,
            "overrides": overrides,
        }
        path.write_text(json.dumps({**payload, **result.to_dict()}, indent=2) + "\n")
        print(f"written {path}")
    return 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="python -m mscvp_lit.diagnose", description=__doc__.split("\n\n")[0])
    top.add_argument(
        "command",
        choices=("sources",),
        help="sources: MAE with true, wrong and no-parallax sources; per-stage entropy and band",
    )
    top.add_argument("--ckpt", help="a Lightning checkpoint of this project (RUN/checkpoints/last.ckpt)")
    top.add_argument("--untrained", action="store_true", help="ablate a freshly initialised network")
    top.add_argument("--split", choices=SPLITS, default="val")
    top.add_argument(
        "--levels",
        type=int,
        help="pyramid levels to evaluate with (default: the training count, as validation; "
        "e.g. model.test_num_levels' count)",
    )
    top.add_argument("--max-samples", type=int, default=None, help="only the first N samples")
    top.add_argument("--json", help="also write the result to this JSON file")
    top.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    top.add_argument("--device", default="cpu", help="where the network runs: cpu, cuda, cuda:1, ...")
    top.add_argument(
        "--ignore-run-overrides",
        action="store_true",
        help="do not read RUN/.hydra/overrides.yaml next to the checkpoint",
    )
    top.add_argument("overrides", nargs="*", help="Hydra overrides of the app config (data=..., model/...)")
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_intermixed_args(argv)
    try:
        return sources_command(args)
    except (ConfigError, CheckpointError, HydraException, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
