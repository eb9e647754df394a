"""Every ``python -m mscvp_lit ...`` command of README.md and experiments/README.md, run in tiny form.

``test_documented_commands.py`` checks that each command composes; this runs each one to its end, as
written except for what a test machine cannot have:

- data: DTU commands (``data=dtu``, the DTU experiments and tables) run on the built-in synthetic scenes
  in DTU layout, as ``debug=smoke`` does; ``data=blendedmvs`` / ``data=mvsnet_folder`` get a generated
  folder of that layout for their ``data.root``;
- budget: ``debug=smoke`` (a few steps at 160x128, CPU, CSV logs); ``+trainer.max_steps`` and
  ``+trainer.val_check_interval`` shrink to fit it;
- checkpoints (``ckpt_path=last.ckpt``, ``init_from=OUT.ckpt``, ...): one tiny training of the command's
  network;
- hardware: ``trainer=gpu``, SLURM (``hydra/launcher=slurm``) and ``trainer.num_nodes`` are dropped;
  ``trainer.devices=N`` becomes 2 CPU processes;
- output dirs go under the test's temporary folder (a ``-m`` sweep and a later command naming the same
  dir share it, as Table 4's two sweeps do).

Each run must exit 0 and, where it writes one, leave ``metrics.json`` with ``status: ok``. Slow: about
20-40 s per command on a 2-core CPU.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from helpers import REPO, cli_env
from test_documented_commands import _shell_words, app_lines

pytestmark = pytest.mark.slow

PLACEHOLDER_CHECKPOINTS = {"last.ckpt", "model.ckpt", "OUT.ckpt"}
DTU_KEYS = ("data.root", "data.train_root", "data.test_root", "data.dtu_gt_root", "data.test_scans")
DROPPED = ("trainer=gpu", "hydra/launcher=slurm", "trainer.num_nodes=")
RUN_TIMEOUT_S = 1800


@dataclass
class Documented:
    """One documented command line: its app words, and the commands chained after it with ``&&``."""

    where: str
    words: list[str]
    chained: list[list[str]] = field(default_factory=list)


def documented_lines() -> list[Documented]:
    commands = []
    for where, rest, variables in app_lines():
        first, *chained = rest.split("&&")
        words = [w for w in _shell_words(first, variables) if w != "..."]
        commands.append(Documented(where, words, [shlex_words(part) for part in chained]))
    return commands


def shlex_words(part: str) -> list[str]:
    return shlex.split(part)


COMMANDS = documented_lines()


@dataclass
class TinyWorld:
    """What the tiny forms point at: generated data roots, tiny checkpoints, the temporary folder."""

    root: Path
    blendedmvs: Path
    mvsnet_folder: Path
    checkpoints: dict[str, Path] = field(default_factory=dict)
    dirs: dict[str, Path] = field(default_factory=dict)

    def checkpoint(self, net: str) -> Path:
        """``checkpoints/last.ckpt`` of a ``debug=smoke`` training of ``model/net=<net>``."""
        if net not in self.checkpoints:
            run_dir = self.root / f"ckpt_{net}"
            result = _run(["debug=smoke", f"model/net={net}", "test=false", f"hydra.run.dir={run_dir}"])
            assert result.returncode == 0, result.stderr[-3000:]
            self.checkpoints[net] = run_dir / "checkpoints" / "last.ckpt"
        return self.checkpoints[net]

    def output_dir(self, documented: str | None = None) -> Path:
        """The temporary folder that stands for a documented output dir (the same one each time), or a
        new one (``None``)."""
        if documented is None:
            documented = f"new{len(self.dirs)}"
        if documented not in self.dirs:
            self.dirs[documented] = self.root / f"dir{len(self.dirs)}"
        return self.dirs[documented]


def _run(args: list[str], module: str = "mscvp_lit") -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=REPO,
        env=cli_env(),
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        check=False,
    )


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TinyWorld]:
    root = tmp_path_factory.mktemp("documented_runs")
    synthetic = root / "synthetic"
    result = _run(
        ["--out", str(synthetic), "--scenes", "3", "--layout", "all", "--height", "128", "--width", "160"],
        module="mscvp_lit.data.synthetic",
    )
    assert result.returncode == 0, result.stderr
    yield TinyWorld(root, synthetic / "blendedmvs", _mvsnet_scene(synthetic / "dtu_test", root / "scenes"))


def _mvsnet_scene(dtu_test: Path, scenes: Path) -> Path:
    """scan1 of the synthetic DTU evaluation layout as an MVSNet scene folder (images/, cams/, pair.txt)."""
    scene = scenes / "scan1"
    (scene / "images").mkdir(parents=True)
    shutil.copytree(dtu_test / "Cameras", scene / "cams")
    shutil.move(scene / "cams" / "pair.txt", scene / "pair.txt")
    for index, image in enumerate(sorted((dtu_test / "Rectified" / "scan1").glob("rect_*_3_r5000.png"))):
        shutil.copy(image, scene / "images" / f"{index:08d}.png")
    return scene


def _data_kind(words: list[str]) -> str:
    data = next((w.split("=", 1)[1] for w in words if w.startswith("data=")), None)
    if data is not None:
        return data
    if any(w == "experiment=main_blendedmvs" for w in words):
        return "blendedmvs"
    if any(w.startswith(("experiment=", "table=")) for w in words):
        return "dtu"
    return "synthetic"


def tiny_form(words: list[str], world: TinyWorld) -> tuple[list[str], bool]:
    """The command's app arguments in tiny form, and whether it is a multirun."""
    multirun = "-m" in words or "--multirun" in words
    if "--cfg" in words:  # prints the composed config, runs nothing
        return words, False
    kind = _data_kind(words)
    net = next((w.split("=", 1)[1] for w in words if w.startswith("model/net=")), "mscvp")
    args: list[str] = []
    for word in words:
        key, _, value = word.partition("=")
        if word in ("-m", "--multirun") or word.startswith(DROPPED):
            continue
        if kind == "dtu" and (key in DTU_KEYS or word == "data=dtu"):
            continue  # the built-in scenes in DTU layout (debug=smoke)
        if key == "data.root":
            word = f"data.root={world.blendedmvs if kind == 'blendedmvs' else world.mvsnet_folder}"
        elif key in ("ckpt_path", "init_from") and (
            value in PLACEHOLDER_CHECKPOINTS or value.endswith("checkpoints/last.ckpt")
        ):
            word = f"{key}={world.checkpoint(net)}"
        elif key == "hydra.sweep.dir":  # shared: Table 4's evaluation sweep reads its training sweep
            word = f"{key}={world.output_dir(value)}"
        elif key == "hydra.run.dir":  # one per command, so that no run is refused for a used dir
            word = f"{key}={world.output_dir()}"
        elif key == "+trainer.max_steps":
            word = f"{key}=4"
        elif key == "+trainer.val_check_interval":
            word = f"{key}=2"
        elif key == "trainer.devices" and value.isdigit() and int(value) > 1:
            word = "trainer.devices=2"
        args.append(word)
    if not any(w.startswith("debug=") for w in args):
        args.append("debug=smoke")
    if kind in ("blendedmvs", "mvsnet_folder") and not any(w.startswith("data=") for w in args):
        args.append(f"data={kind}")  # debug=smoke keeps the data named on the command line only
    if any(w.startswith("trainer.devices=2") for w in args):
        args += ["trainer.accelerator=cpu", "trainer.strategy=ddp"]
    if multirun:
        if not any(w.startswith("hydra.sweep.dir=") for w in args):
            args.append(f"hydra.sweep.dir={world.output_dir()}")
        args.insert(0, "-m")
    elif not any(w.startswith("hydra.run.dir=") for w in args):
        args.append(f"hydra.run.dir={world.output_dir()}")
    return args, multirun


def _chained_args(chained: list[str], world: TinyWorld) -> tuple[str, list[str]]:
    """``python -m mscvp_lit.tables collect /tmp/t3`` -> (module, arguments with the dirs mapped)."""
    assert chained[:2] == ["python", "-m"], chained
    module, args = chained[2], chained[3:]
    return module, [str(world.output_dir(a)) if a in world.dirs else a for a in args]


def _check_outputs(args: list[str], multirun: bool) -> None:
    key = "hydra.sweep.dir=" if multirun else "hydra.run.dir="
    out = next((Path(w.split("=", 1)[1]) for w in args if w.startswith(key)), None)
    if out is None:
        return
    metrics = [out / "metrics.json"] if not multirun else sorted(out.glob("*/metrics.json"))
    assert metrics, f"no metrics.json under {out}"
    for path in metrics:
        if path.is_file():
            status = json.loads(path.read_text())["status"]
            assert status in ("ok", "skipped"), f"{path}: {status}"


def test_every_app_command_is_listed() -> None:
    assert len(COMMANDS) >= 40
    assert any("model.test_num_levels=6" in " ".join(c.words) for c in COMMANDS)


@pytest.mark.parametrize("command", COMMANDS, ids=[c.where for c in COMMANDS])
def test_documented_command_runs_in_tiny_form(command: Documented, world: TinyWorld) -> None:
    args, multirun = tiny_form(command.words, world)
    result = _run(args)
    assert result.returncode == 0, f"{command.where}\nran: {args}\n{result.stderr[-4000:]}"
    if "--cfg" not in args:
        _check_outputs(args, multirun)
    for chained in command.chained:
        module, chained_args = _chained_args(chained, world)
        followed = _run(chained_args, module=module)
        assert followed.returncode == 0, f"{command.where}: {chained}\n{followed.stderr[-3000:]}"


def test_the_level_count_example_runs_six_levels(world: TinyWorld) -> None:
    """README's ``model.test_num_levels=6`` example, on 160x128 scenes where 6 levels fit (a 5x4 coarsest)."""
    example = next(c for c in COMMANDS if "model.test_num_levels=6" in " ".join(c.words))
    args, _ = tiny_form(example.words, world)
    result = _run(args)
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = Path(next(w.split("=", 1)[1] for w in args if w.startswith("hydra.run.dir=")))
    assert json.loads((run_dir / "metrics.json").read_text())["test_num_levels"] == 6
    assert re.search(r"test_num_levels: 6", (run_dir / "config_resolved.yaml").read_text())
