"""The whole faithful test path against what the official CVP-MVSNet eval.py wrote for a real DTU view.

``../shared/fixtures/official_eval/`` holds an official-format checkpoint and the depth map eval.py saved
for reference view 0 of ``../shared/data/dtu_scan24_mini`` (sources 1, 10, 9, 12; 1600x1184, 5 levels,
batch-statistics BatchNorm since eval.py never calls ``model.eval()``). This test converts the
checkpoint and runs the README's faithful-evaluation command on that view (a data root whose pair.txt
holds view 0 only, as the official run had), then compares the written depth map.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import REPO, SHARED, SUBPROCESS_TIMEOUT_S, cli_env
from mscvp_lit.formats import read_pfm

FIXTURE = SHARED / "fixtures" / "official_eval"
DTU_MINI = SHARED / "data" / "dtu_scan24_mini"


def _view0_root(root: Path) -> Path:
    """A DTU evaluation root holding the sample's files with pair.txt cut to its first entry (view 0)."""
    (root / "Cameras").mkdir(parents=True)
    for cam in (DTU_MINI / "Cameras").glob("*_cam.txt"):
        (root / "Cameras" / cam.name).symlink_to(cam)
    (root / "Rectified").symlink_to(DTU_MINI / "Rectified")
    shutil.copy(DTU_MINI / "scan_list_test.txt", root / "scan_list_test.txt")
    lines = (DTU_MINI / "Cameras" / "pair.txt").read_text().splitlines()
    (root / "Cameras" / "pair.txt").write_text("\n".join(["1", lines[1], lines[2]]) + "\n")
    return root


@pytest.mark.slow
def test_faithful_cli_reproduces_official_eval_py(tmp_path: Path) -> None:
    if not (FIXTURE / "official_eval_scan24_view0.npz").is_file() or not DTU_MINI.is_dir():
        pytest.skip(f"{FIXTURE} or {DTU_MINI} not present")
    converted = tmp_path / "cvp_converted.ckpt"
    subprocess.run(
        [sys.executable, "-m", "mscvp_lit.compat", "convert", str(FIXTURE / "cvp_mvsnet_random_official_format.ckpt"),
         str(converted), "--variant", "cvp_mvsnet"],
        cwd=REPO, env=cli_env(), check=True, capture_output=True, text=True,
    )  # fmt: skip
    root = _view0_root(tmp_path / "dtu")
    run_dir = tmp_path / "run"
    # the README's faithful-evaluation command with this test's paths, and where the run writes
    command = [
        "data=dtu", f"data.root={root}", "data.test_scans=[24]", "train=false", f"ckpt_path={converted}",
        "model/net=cvp_official", f"hydra.run.dir={run_dir}",
    ]  # fmt: skip
    result = subprocess.run(
        [sys.executable, "-m", "mscvp_lit", *command],
        cwd=REPO, env=cli_env(), capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S, check=False,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    ours = read_pfm(run_dir / "depth" / "scan24" / "00000000.pfm")
    official = np.load(FIXTURE / "official_eval_scan24_view0.npz")["depth"]
    assert ours.shape == official.shape == (1184, 1600)
    valid = np.isfinite(ours) & np.isfinite(official) & (ours > 0) & (official > 0)
    assert valid.mean() > 0.99
    diff = np.abs(ours[valid].astype(np.float64) - official[valid])
    assert np.median(diff) < 0.01, f"median |depth difference| {np.median(diff):.4f} mm"
    assert (diff > 1.0).mean() < 1e-3, f"{(diff > 1.0).mean():.2%} of pixels off by more than 1 mm"
