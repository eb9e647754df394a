"""Check the values of a composed config against the annotations of the classes they build.

Hydra leaves the groups (data, model, trainer, ...) free-form, so ``data.train_resize=128`` or
``...num_hypotheses=abc`` used to reach the component and fail there (``'int' object is not
iterable``). :func:`type_problems` finds them before anything runs: each node with a ``_target_`` is
checked against the ``__init__`` annotations of that class (and of its bases, for ``**kwargs``). Only
what can be decided is refused: plain values (bool, int, float, str, None), lists and literals; a value
for any other annotated type passes.
"""

from __future__ import annotations

import collections.abc
import inspect
import os
import types
import typing
from pathlib import Path
from typing import Any, Literal, Union

import hydra
from omegaconf import DictConfig, ListConfig, OmegaConf

_HYDRA_KEYS = {"_target_", "_partial_", "_recursive_", "_convert_", "_args_"}
_SEQUENCES = (list, tuple, collections.abc.Sequence, collections.abc.MutableSequence)
_MAPPINGS = (dict, collections.abc.Mapping, collections.abc.MutableMapping)


def _init_hints(target: str) -> dict[str, Any]:
    """Annotations of the ``__init__`` parameters of ``target`` and its bases (empty when unknown)."""
    try:
        obj = hydra.utils.get_object(target)
    except Exception:
        return {}
    functions = (
        [vars(c)["__init__"] for c in reversed(obj.__mro__) if "__init__" in vars(c)]
        if inspect.isclass(obj)
        else [obj]
    )
    hints: dict[str, Any] = {}
    for function in functions:
        try:
            found = typing.get_type_hints(function)
            parameters = inspect.signature(function).parameters
        except Exception:  # an annotation that cannot be resolved here: that class is not checked
            continue
        hints.update({k: v for k, v in found.items() if k in parameters and k != "return"})
    return hints


def matches(value: Any, hint: Any) -> bool:
    """Whether ``value`` (a plain config value) can be ``hint``; True where that cannot be decided."""
    if hint is Any or isinstance(hint, typing.TypeVar):
        return True
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Union or origin is types.UnionType:
        return any(matches(value, arg) for arg in args)
    if origin is Literal:
        return value in args
    if hint is type(None):
        return value is None
    if isinstance(value, dict) and "_target_" in value:
        return True  # built by Hydra; checked on its own
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if hint in (Path, os.PathLike) or origin is os.PathLike:
        return isinstance(value, str)
    if hint in _SEQUENCES or origin in _SEQUENCES:
        if not isinstance(value, (list, tuple)):
            return False
        items = [a for a in args if a is not Ellipsis]
        return not items or all(any(matches(v, a) for a in items) for v in value)
    if hint in _MAPPINGS or origin in _MAPPINGS:
        return isinstance(value, dict)
    return True


def _hint_text(hint: Any) -> str:
    if isinstance(hint, type):
        return hint.__name__
    return str(hint).replace("typing.", "").replace("collections.abc.", "").replace("NoneType", "None")


def _is_sequence_hint(hint: Any) -> bool:
    origin = typing.get_origin(hint)
    if origin is Union or origin is types.UnionType:
        return any(_is_sequence_hint(arg) for arg in typing.get_args(hint))
    return hint in _SEQUENCES or origin in _SEQUENCES


def _walk(node: Any, path: str, problems: list[str]) -> None:
    if isinstance(node, dict):
        target = node.get("_target_")
        if isinstance(target, str):
            hints = _init_hints(target)
            name = target.rpartition(".")[2]
            for key, value in node.items():
                if key in _HYDRA_KEYS or key not in hints or matches(value, hints[key]):
                    continue
                example = f" (a list: {path}.{key}=[...])" if _is_sequence_hint(hints[key]) else ""
                problems.append(
                    f"{path}.{key}={value!r} has the wrong type: {name} expects "
                    f"{_hint_text(hints[key])}{example}"
                )
        for key, value in node.items():
            _walk(value, f"{path}.{key}", problems)
    elif isinstance(node, list):
        for index, value in enumerate(node):
            _walk(value, f"{path}.{index}", problems)


def type_problems(cfg: DictConfig, keys: tuple[str, ...]) -> list[str]:
    """One line per value under ``keys`` whose type its component does not accept."""
    problems: list[str] = []
    for key in keys:
        node = OmegaConf.select(cfg, key, default=None, throw_on_missing=False)
        if not isinstance(node, (DictConfig, ListConfig)):
            continue
        try:
            plain = OmegaConf.to_container(node, resolve=True)
        except Exception:  # an unresolvable interpolation is reported when the node is built
            continue
        _walk(plain, key, problems)
    return problems
