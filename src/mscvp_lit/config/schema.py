"""The typed top level of the app's configuration (``conf/main.yaml``).

Hydra merges ``conf/main.yaml`` onto :class:`AppConfig`, so a wrong type (``train=flase``, ``seed=abc``)
is refused when the configuration is composed, before anything runs, also in ``--cfg job`` and before
a multirun launches its jobs. Every top-level key lives here: a config group that adds one (as
``conf/protocol/levels`` adds ``protocol``) declares it below. ``import mscvp_lit`` registers the schema,
so code that composes ``main`` with Hydra's compose API imports the package first.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore

SCHEMA_NAME = "app_schema"


@dataclass
class SweepConfig:
    """``sweep.*``: how a multirun treats rows that already ran into its sweep dir."""

    # skip the rows whose metrics.json says ok; failed and missing rows run again
    skip_done: bool = False


# Optional[...] rather than "X | None": OmegaConf reads these annotations at run time
@dataclass
class AppConfig:
    """Top-level keys; the groups (data, model, ...) are free-form and checked when instantiated."""

    task_name: str = "mscvp"
    train: bool = True
    test: bool = True
    ckpt_path: Optional[str] = None  # noqa: UP045
    init_from: Optional[str] = None  # noqa: UP045
    init_strict: bool = True
    seed: int = 42
    stop_on_nonfinite_loss: bool = True
    overwrite: bool = False
    sweep: SweepConfig = field(default_factory=SweepConfig)
    synthetic_layout: str = "dtu"
    epipolar_pixel_interval: float = 1.0
    experiment_name: Optional[str] = None  # noqa: UP045
    tags: list[str] = field(default_factory=list)
    data: Any = None
    model: Any = None
    trainer: Any = None
    logger: Any = None
    callbacks: Any = None
    paths: Any = None
    protocol: Any = None
    table4: Any = None


def register_schema() -> None:
    """Store :class:`AppConfig` as ``app_schema`` (the first entry of ``conf/main.yaml``'s defaults)."""
    ConfigStore.instance().store(name=SCHEMA_NAME, node=AppConfig)
