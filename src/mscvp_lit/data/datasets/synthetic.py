"""The built-in synthetic scenes (``conf/data/synthetic.yaml``, the default data): generated on first use
by :mod:`mscvp_lit.data.synthetic` into a cache folder named after every generation parameter, and read
through the DTU or BlendedMVS layouts."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..base import Layout, MVSDataModule, node_value
from ..samples import DepthPolicy
from ..synthetic import SyntheticParams, ensure_generated, scan_name
from ..synthetic.generate import GENERATOR_VERSION
from ..synthetic.scene import DEFAULT_ARRANGEMENT
from .blendedmvs import BlendedMVSLayout
from .dtu import DTUTestLayout, DTUTrainLayout


def _size_or_none(value: Any) -> tuple[int, int] | None:
    return None if value is None else (int(value[0]), int(value[1]))


def synthetic_folder_name(
    num_train: int,
    num_val: int,
    num_test: int,
    views: int,
    lights: int,
    height: int,
    width: int,
    seed: int,
    layout: str,
    arrangement: str = DEFAULT_ARRANGEMENT,
) -> str:
    """The cache folder name of a synthetic data set: a readable key of every generation parameter (the
    default arrangement unnamed, so earlier caches keep their name).

    ``conf/data/synthetic.yaml`` calls it for ``dtu_gt_root`` (resolver ``mscvp_synthetic_folder``).
    """
    name = f"g{GENERATOR_VERSION}_seed{seed}_{num_train}-{num_val}-{num_test}_{views}v{lights}l_{height}x{width}_{layout}"
    return name if arrangement == DEFAULT_ARRANGEMENT else f"{name}_{arrangement}"


class SyntheticDataModule(MVSDataModule):
    """Built-in synthetic scenes, generated on first use into ``root/<key of the parameters>`` (``root``
    is the cache folder; see :func:`synthetic_folder_name`). Scans ``scan1 ..`` are split in order into
    train / val / test. ``dtu_gt_root`` defaults to the generated DTU point-cloud ground truth.

    Args (beyond :class:`MVSDataModule`):
        num_train_scenes, num_val_scenes, num_test_scenes: scenes per split.
        num_views: cameras per scene (pair.txt lists the others best first).
        num_lights: lights of the training layout (light 3 is the test light).
        image_size: [H, W] of the generated images (K is written at that size).
        scene_seed: seed of the scene generator.
        layout: ``dtu`` (training layout for train/val, evaluation layout for test, with DTU point-cloud
            ground truth at ``dtu_gt_root``) or ``blendedmvs``.
        train_lights, val_lights: lights used by the training / validation samples (default: all / [3]).
        arrangement: ``tabletop`` (primitives on one fixed ground: depth readable from the pixel
            position, a matching-free shortcut) or ``scattered`` (random positions, ground, backdrop and
            texture scales: only parallax tells the depth); see :mod:`mscvp_lit.data.synthetic.scene`.
    """

    option = "synthetic"

    @classmethod
    def root_problems(cls, node: Mapping[str, Any], cache_dir: Path | None) -> list[str]:
        """The scenes are generated on first use, so ``root`` need not exist yet; but only under the cache
        (``paths.cache_dir``): a root elsewhere is a user's data folder given without ``data=``."""
        from ..detect import synthetic_root_problem

        root = node_value(node, "root")
        if root is None:
            return []
        problem = synthetic_root_problem(Path(str(root)), cache_dir)
        return [problem] if problem else []

    def __init__(
        self,
        root: str | Path | None = None,
        num_train_scenes: int = 5,
        num_val_scenes: int = 1,
        num_test_scenes: int = 2,
        num_views: int = 10,
        num_lights: int = 7,
        image_size: Sequence[int] = (128, 160),
        scene_seed: int = 0,
        layout: str = "dtu",
        train_lights: Sequence[int] | None = None,
        val_lights: Sequence[int] | None = (3,),
        arrangement: str = DEFAULT_ARRANGEMENT,
        **kwargs: Any,
    ) -> None:
        super().__init__(root=root, **kwargs)
        if self.root is None:
            raise ValueError("SyntheticDataModule: root (the cache folder for generated scenes) is not set")
        if min(num_train_scenes, num_val_scenes, num_test_scenes) < 1:
            raise ValueError("SyntheticDataModule: every split needs at least one scene")
        if layout not in ("dtu", "blendedmvs"):
            raise ValueError(f"SyntheticDataModule: layout must be 'dtu' or 'blendedmvs', got {layout!r}")
        height, width = _size_or_none(image_size) or (128, 160)
        self.params = SyntheticParams(
            num_scenes=num_train_scenes + num_val_scenes + num_test_scenes,
            num_views=num_views,
            num_lights=num_lights,
            height=height,
            width=width,
            seed=scene_seed,
            layouts=(layout,),
            arrangement=arrangement,
        )
        self.layout = layout
        names = [scan_name(i) for i in range(self.params.num_scenes)]
        self.scans = {
            "train": names[:num_train_scenes],
            "val": names[num_train_scenes : num_train_scenes + num_val_scenes],
            "test": names[num_train_scenes + num_val_scenes :],
        }
        self.lights = {
            "train": tuple(train_lights) if train_lights is not None else tuple(range(num_lights)),
            "val": tuple(val_lights) if val_lights is not None else tuple(range(num_lights)),
        }
        for split, lights in self.lights.items():
            if any(not 0 <= int(light) < num_lights for light in lights):
                raise ValueError(
                    f"SyntheticDataModule: {split}_lights {list(lights)} outside 0..{num_lights - 1}"
                )
        self.folder_name = synthetic_folder_name(
            num_train_scenes,
            num_val_scenes,
            num_test_scenes,
            num_views,
            num_lights,
            height,
            width,
            scene_seed,
            layout,
            arrangement,
        )
        self.data_dir = self.root / self.folder_name
        if self.dtu_gt_root is None:
            self.dtu_gt_root = self.data_dir / "dtu_gt"

    def prepare_data(self) -> None:
        ensure_generated(self.root, self.params, self.folder_name)  # type: ignore[arg-type]

    def _source(self, split: str) -> tuple[Layout, list[str], DepthPolicy]:
        ensure_generated(self.root, self.params, self.folder_name)  # type: ignore[arg-type]
        if self.layout == "blendedmvs":
            return BlendedMVSLayout(self.data_dir / "blendedmvs"), self.scans[split], "required"
        if split == "test":
            return DTUTestLayout(self.data_dir / "dtu_test"), self.scans["test"], "required"
        lights = tuple(int(x) for x in self.lights[split])
        return DTUTrainLayout(self.data_dir / "dtu_train", lights), self.scans[split], "required"
