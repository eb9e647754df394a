"""Photos -> point cloud in one command: ``python -m mscvp_lit.reconstruct --images DIR --out OUT``.

Runs the COLMAP bridge (:mod:`mscvp_lit.colmap`) into ``OUT/scene``, then the app's own test path on it
(``data=mvsnet_folder train=false ckpt_path=...``, composed from ``conf/`` like ``python -m mscvp_lit``)
into ``OUT/run``: a depth map per view and the fused ``OUT/run/points/scene.ply``. One progress display
on stderr; the last lines name the scene, the depth maps and the cloud. Anything after ``--`` is passed
to the app as Hydra overrides (``-- model/net=mscvp_official`` for converted official weights).

Without ``--ckpt`` the packaged checkpoint ``mscvp_lit/weights/real_frames.ckpt`` is used (its card,
``real_frames.json``, says how it was trained and how accurate it is; one line of it is printed). Exit
status 2 on bad input, without pycolmap or without a checkpoint.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import shlex
import shutil
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import lightning as L

from mscvp_lit.callbacks.batch_hooks import BatchEnd, BatchEndHooks
from mscvp_lit.colmap.bridge import (
    SCENE_ERRORS,
    STAGES_FROM_MODEL,
    STAGES_FROM_PHOTOS,
    build_scene,
    scene_error_line,
)
from mscvp_lit.colmap.bridge import build_parser as colmap_parser
from mscvp_lit.colmap.progress import Progress
from mscvp_lit.colmap.scene import SceneError, check_output_dir

PACKAGED_CKPT = Path(__file__).resolve().parent / "weights" / "real_frames.ckpt"
# beside it: how it was trained and how accurate it is on held-out real frames
PACKAGED_CARD = PACKAGED_CKPT.with_suffix(".json")
SCAN = "scene"
NO_CHECKPOINT = (
    "no checkpoint: this installation ships no trained weights ({packaged} is absent). Pass one with "
    "--ckpt PATH: a Lightning checkpoint of this network (e.g. RUN/checkpoints/last.ckpt of a training "
    "with python -m mscvp_lit). Converted official DTU weights (python -m mscvp_lit.compat convert ...; "
    "then add -- model/net=mscvp_official) are better than anything trained on the built-in scenes, "
    "where you have them"
)


class ViewProgress(BatchEndHooks):
    """Redraws one progress stage ("depth maps and fusion: 12/71 views") while the app tests the scene."""

    def __init__(self, index: int, total: int) -> None:
        super().__init__()
        self.progress = Progress(total, done_stages=index - 1)

    def on_test_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.progress.stage("depth maps and fusion")

    def test_batch_done(self, trainer: L.Trainer, end: BatchEnd) -> None:
        total = trainer.num_test_batches[0] if trainer.num_test_batches else "?"
        self.progress.update(f"{end.batch_idx + 1}/{total} views")

    def on_test_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        total = trainer.num_test_batches[0] if trainer.num_test_batches else 0
        self.progress.done(f"{total} depth maps, fused")


def packaged_summary(card: Path) -> str:
    """One line on the packaged weights from their card (``real_frames.json``)."""
    info = json.loads(card.read_text())
    held_out = info["held_out"]
    return (
        f"weights: {card.with_suffix('.ckpt').name}, {info['trained_on']}; on {held_out['frames']} held-out "
        f"frames at {held_out['size']} its depth is off by {held_out['mae_mm']:.0f} mm on average (a constant "
        f"depth per frame: {held_out['constant_depth_mae_mm']:.0f} mm; a plane sweep: "
        f"{held_out['plane_sweep_mae_mm']:.0f} mm): {info['caveat']}"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m mscvp_lit.reconstruct",
        description=__doc__.split("\n")[0],
        epilog="Hydra overrides for the app go after --, e.g. -- model/net=mscvp_official",
    )
    parser.add_argument("--images", required=True, help="folder of photos (searched recursively)")
    parser.add_argument("--out", required=True, help="output folder (must be absent or empty): scene/, run/")
    parser.add_argument("--ckpt", default=None, help=f"checkpoint (default: {PACKAGED_CKPT} where present)")
    parser.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    parser.add_argument(
        "--colmap",
        default="",
        help='more options of python -m mscvp_lit.colmap, e.g. --colmap="--matcher sequential"',
    )
    return parser


def evaluation_levels(rows: int, card: Path = PACKAGED_CARD) -> int | None:
    """Pyramid levels for depth maps of ``rows`` rows with the packaged weights: the count whose coarsest
    level is nearest the one they trained at (128 rows, 3 levels: 32), so that DHS1 sees the scale it
    learned and every finer level refines (3..7; None without the card's training size)."""
    try:
        info = json.loads(card.read_text())
        trained_rows, trained_levels = int(info["trained_size"][0]), int(info["trained_levels"])
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return None
    coarsest = trained_rows / 2 ** (trained_levels - 1)
    return min(max(1 + round(math.log2(rows / coarsest)), 3), 7)


def app_overrides(scene: Path, run_dir: Path, ckpt: Path, stage: int, total: int) -> list[str]:
    """The app's test path on ``scene``: data=mvsnet_folder train=false ckpt_path, outputs in ``run_dir``."""
    return [
        "data=mvsnet_folder",
        f"data.root={scene}",
        "train=false",
        f"ckpt_path={ckpt}",
        # the data's default start weights (a training's init_from) have no part in evaluating a checkpoint
        "init_from=null",
        f"paths.output_dir={run_dir}",
        "logger=none",
        "++trainer.enable_progress_bar=false",
        "~callbacks.progress",
        "callbacks.test_export.evaluator=none",
        f"+callbacks.view_progress._target_={ViewProgress.__module__}.{ViewProgress.__qualname__}",
        f"+callbacks.view_progress.index={stage}",
        f"+callbacks.view_progress.total={total}",
    ]


def run_app(overrides: list[str]) -> dict[str, Any]:
    """Compose ``conf/main.yaml`` with ``overrides`` and run it like ``python -m mscvp_lit`` does."""
    from hydra import compose, initialize_config_dir

    from mscvp_lit.app.logs import quiet_libraries
    from mscvp_lit.app.run import run
    from mscvp_lit.config.compose import config_dir

    quiet_libraries()
    for module in ("lightning", "torch.utils.data"):  # set-up notes of the libraries, not about the photos
        warnings.filterwarnings("ignore", category=UserWarning, module=module)
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3", job_name="reconstruct"):
        cfg = compose("main", overrides=overrides)
    with contextlib.redirect_stdout(io.StringIO()):  # the app's summary table: the paths below say it
        return run(cfg)


def ply_vertex_count(path: Path) -> int:
    """The ``element vertex N`` of a PLY header."""
    with open(path, "rb") as handle:
        for raw in handle:
            line = raw.decode("ascii", "replace").strip()
            if line.startswith("element vertex"):
                return int(line.split()[2])
            if line == "end_header":
                break
    return 0


def cloud_density_of(run_dir: Path) -> dict[str, float]:
    """The scene cloud's ``points_per_view``, ``fused_pixel_share`` and ``confident_pixel_share`` from
    the run's ``pointcloud_metrics.json`` (empty where the run wrote none)."""
    path = run_dir / "pointcloud_metrics.json"
    if not path.is_file():
        return {}
    scan = json.loads(path.read_text()).get("scans", {}).get(SCAN, {})
    keys = ("points_per_view", "fused_pixel_share", "confident_pixel_share")
    return {key: float(scan[key]) for key in keys if isinstance(scan.get(key), int | float)}


def density_note(density: dict[str, float]) -> str:
    """``, 17 per view, 0.02 % of the views' pixels`` (empty without the numbers)."""
    if "points_per_view" not in density or "fused_pixel_share" not in density:
        return ""
    return f", {density['points_per_view']:.0f} per view, {100 * density['fused_pixel_share']:.2f} % of the views' pixels"


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra: list[str] = []
    if "--" in argv:
        cut = argv.index("--")
        argv, extra = argv[:cut], argv[cut + 1 :]
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    ckpt = Path(args.ckpt) if args.ckpt else PACKAGED_CKPT
    try:
        if not ckpt.is_file():
            if args.ckpt:
                raise SceneError(f"--ckpt {ckpt}: no such file")
            raise SceneError(NO_CHECKPOINT.format(packaged=PACKAGED_CKPT))
        check_output_dir(out, args.overwrite)
        if not args.ckpt and PACKAGED_CARD.is_file():
            print(packaged_summary(PACKAGED_CARD), file=sys.stderr)
        scene_args = colmap_parser().parse_args(
            ["--images", args.images, "--out", str(out / SCAN), "--overwrite", *shlex.split(args.colmap)]
        )
        stages = (STAGES_FROM_MODEL if scene_args.sparse else STAGES_FROM_PHOTOS) + 1
        summary = build_scene(scene_args, Progress(stages))
    except SCENE_ERRORS as err:
        print(scene_error_line(err), file=sys.stderr)
        return 2

    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from mscvp_lit.app.messages import describe_compose_error, user_message
    from mscvp_lit.errors import CheckpointError, ConfigError, DataFormatError

    run_dir = out / "run"
    if run_dir.exists():  # a previous run's outputs (--overwrite)
        shutil.rmtree(run_dir)
    levels: list[str] = []
    user_levels = any(o.lstrip("+").startswith("model.test_num_levels=") for o in extra)
    if not args.ckpt and not user_levels:
        count = evaluation_levels(int(str(summary["size"]).split("x")[1]))
        if count is not None:
            levels = [f"model.test_num_levels={count}"]
            print(
                f"depth maps with {count} pyramid levels (the packaged weights' coarsest level at the size "
                "they trained at; -- model.test_num_levels=N for another count)",
                file=sys.stderr,
            )
    try:
        payload = run_app([*app_overrides(out / SCAN, run_dir, ckpt, stages, stages), *levels, *extra])
    except (ConfigError, DataFormatError, CheckpointError) as err:
        print(user_message(err), file=sys.stderr)
        return 2
    except (HydraException, OmegaConfBaseException) as err:  # an override after -- that does not compose
        print(f"error: {describe_compose_error(err)}", file=sys.stderr)
        return 2
    except ValueError as err:  # e.g. the fusion refusing depth maps the network filled with NaN
        print(f"error: depth maps or fusion failed: {err}. Written so far: {run_dir}", file=sys.stderr)
        return 1
    ply = run_dir / "points" / f"{SCAN}.ply"
    points = ply_vertex_count(ply) if ply.is_file() else 0
    density = cloud_density_of(run_dir)
    print(f"scene:      {out / SCAN}  ({summary['views']} views at {summary['size']}; {summary['cameras']})")
    print(f"depth maps: {run_dir / 'depth' / SCAN}/*.pfm")
    print(f"points:     {ply}  ({points} points{density_note(density)})")
    for warning in payload.get("warnings") or []:
        if points:  # the empty cloud's advice for photos follows
            print(f"warning: {warning} (after -- here)", file=sys.stderr)
    if points == 0:
        print(
            "warning: the fused cloud is empty: no pixel's depth agreed across enough views. Likely "
            "causes: a checkpoint not trained for photos like these (try converted official DTU "
            "weights), or depth ranges that miss the scene (see the depth-range figures under "
            f"{run_dir}); looser fusion: -- callbacks.test_export.fusion=synthetic",
            file=sys.stderr,
        )
    summary.update(
        run=str(run_dir), points_file=str(ply), fused_points=points, status=payload["status"], **density
    )
    (out / "reconstruct.json").write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
