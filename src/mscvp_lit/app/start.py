"""The weights a run starts from: ``init_from`` (the data's packaged default or the user's), ``ckpt_path``
checked before anything trains, the one start-up line, and the checkpoint the test step evaluates."""

from __future__ import annotations

import logging
from typing import Any

from omegaconf import DictConfig

from mscvp_lit.app.context import choice, is_rank_zero, user_set
from mscvp_lit.errors import ConfigError

log = logging.getLogger("mscvp_lit")


def checkpoint_to_test(trainer: Any, cfg: DictConfig) -> str | None:
    """Best-by-val checkpoint of this fit, else its last one, else the given ``ckpt_path``."""
    callback = getattr(trainer, "checkpoint_callback", None)
    if cfg.get("train") and callback is not None:
        if getattr(callback, "best_model_path", ""):
            return str(callback.best_model_path)
        if getattr(callback, "last_model_path", ""):
            return str(callback.last_model_path)
        return None
    return cfg.get("ckpt_path")


def start_weights(cfg: DictConfig, model: Any) -> str | None:
    """The ``init_from`` this run loads, or None. A default of the data's schedule (the packaged
    pretraining) gives way to ``ckpt_path`` and is left out, with a line saying so, where the configured
    network does not fit it; given on the command line, neither is allowed (ConfigError)."""
    from mscvp_lit.checkpoints import read_checkpoint, state_dict_mismatch
    from mscvp_lit.weights import resolve_weights

    init_from, ckpt_path = cfg.get("init_from"), cfg.get("ckpt_path")
    if init_from is None:
        return None
    if user_set("init_from"):
        if ckpt_path is not None:
            raise ConfigError(
                f"init_from={init_from} and ckpt_path={ckpt_path} are both set: ckpt_path resumes a "
                "training (or evaluates a checkpoint), init_from starts one from other weights; keep one"
            )
        return str(init_from)
    if ckpt_path is not None:
        return None
    saved = read_checkpoint(resolve_weights(str(init_from)))["state_dict"]
    problems = state_dict_mismatch(saved, model.state_dict())
    if problems:
        print(
            f"mscvp_lit: starting from random weights (seed {cfg.seed}): the data's default start "
            f"init_from={init_from} is for the default network (model/net=mscvp) and does not fit this one "
            f"({problems.split(';')[0]}); give init_from=PATH for weights of this network",
            flush=True,
        )
        return None
    return str(init_from)


def describe_start(cfg: DictConfig, init_from: str | None) -> str:
    """One line: the weights a training starts from."""
    from mscvp_lit.weights import card, is_packaged

    if cfg.get("ckpt_path") is not None:
        return f"mscvp_lit: resuming from ckpt_path={cfg.ckpt_path}"
    if init_from is None:
        scratch = "init_from=null" if user_set("init_from") else "no init_from"
        return f"mscvp_lit: starting from random weights (seed {cfg.seed}; {scratch})"
    if is_packaged(init_from):
        info = card(init_from.split(":", 1)[1])
        return (
            f"mscvp_lit: starting from the packaged weights init_from={init_from} ({info['trained_on']}); "
            "init_from=null trains from scratch"
        )
    return f"mscvp_lit: starting from the weights of init_from={init_from}"


def load_checkpoints(cfg: DictConfig, model: Any) -> None:
    """Check ``ckpt_path`` and load ``init_from`` before anything is trained (CheckpointError); a
    training prints one line on the weights it starts from."""
    from mscvp_lit.checkpoints import check_checkpoint, load_initial_weights
    from mscvp_lit.weights import resolve_weights

    net_choice = choice("model/net")
    init_from, ckpt_path = start_weights(cfg, model), cfg.get("ckpt_path")
    if init_from is not None:
        left = load_initial_weights(
            model, resolve_weights(init_from), strict=bool(cfg.init_strict), net_choice=net_choice
        )
        if left:
            log.warning(
                "init_from=%s: %d parameter(s) keep their initial values, first %s",
                init_from,
                len(left),
                left[0],
            )
    if ckpt_path is not None:
        check_checkpoint(
            ckpt_path, model, key="ckpt_path", net_choice=net_choice, resume=bool(cfg.get("train"))
        )
    if cfg.get("train") and is_rank_zero():
        print(describe_start(cfg, init_from), flush=True)
