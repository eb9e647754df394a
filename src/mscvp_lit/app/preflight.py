"""Checks that run before training, so that a run does not fail hours later on something that could be
known at start-up: every split's dataset (files, scan lists, pair lists), pyramid levels against the image
sizes, and the test-time inputs of callbacks (the DTU ground truth)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from mscvp_lit.errors import ConfigError, DataFormatError
from mscvp_lit.geometry.cameras import pyramid_sizes


def levels_by_split(model: Any) -> dict[str, int | None]:
    """Pyramid levels each split runs: validation runs the training levels, test ``test_num_levels``."""
    trained = getattr(getattr(model, "net", None), "num_levels", None)
    tested = getattr(model, "test_num_levels", None) or trained
    return {"train": trained, "val": trained, "test": tested}


def check_levels(datamodule: Any, model: Any, splits: Sequence[str]) -> None:
    """Raise :class:`ConfigError` when a split's images are too small for the levels it runs."""
    levels = levels_by_split(model)
    for split in splits:
        dataset = getattr(datamodule, f"{split}_dataset", None)
        count = levels[split]
        if count is None or dataset is None or not hasattr(dataset, "output_sizes"):
            continue
        for height, width in sorted(dataset.output_sizes()):
            try:
                pyramid_sizes(height, width, count)
            except ValueError as err:
                key = "model.test_num_levels" if split == "test" else "model.net.num_levels"
                raise ConfigError(
                    f"{key}={count} is too many pyramid levels for the {split} images ({width}x{height}): "
                    f"{err}; lower {key} or give larger images (data.{split}_resize)"
                ) from None


def splits_of_run(train: bool, test: bool) -> list[str]:
    return (["train", "val"] if train else []) + (["test"] if test else [])


def check_run_inputs(
    datamodule: Any, model: Any, callbacks: Sequence[Any], *, train: bool, test: bool
) -> None:
    """Build the datasets the run needs and check them, the levels and the callbacks' test inputs.

    Raises :class:`~mscvp_lit.errors.DataFormatError` (a data file) or :class:`ConfigError`.
    """
    try:
        datamodule.prepare_data()
        for stage in (["fit"] if train else []) + (["test"] if test else []):
            datamodule.setup(stage)
    except DataFormatError:
        raise
    except (ValueError, FileNotFoundError) as err:  # a data setting that cannot work, e.g. no scans
        raise ConfigError(f"data: {err}") from err
    check_levels(datamodule, model, splits_of_run(train, test))
    if test:
        for callback in callbacks:
            check = getattr(callback, "check_test_inputs", None)
            if check is not None:
                check(datamodule)
