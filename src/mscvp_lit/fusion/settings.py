"""What every fusion method's settings share: command-line option metadata and :class:`MethodSettings`."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

if TYPE_CHECKING:
    import numpy as np

    from mscvp_lit.fusion.inputs import FusionInputs

_M = TypeVar("_M", bound="MethodSettings")


@dataclass(frozen=True)
class Flag:
    """A setting's option of the re-fuse command (``--conf-threshold VALUE`` for ``conf_threshold``):
    ``type`` parses the value, ``help`` is its help text. Settings without one are given in the config
    (``fusion_overrides``) or as keywords of :func:`mscvp_lit.fusion.fuse` only."""

    type: Callable[[str], object]
    help: str


def option(type: Callable[[str], object], help: str) -> dict[str, Flag]:
    """The ``metadata`` of a settings field that has a command-line option."""
    return {"flag": Flag(type, help)}


class MethodSettings:
    """The base of a fusion method's settings dataclass: its name, whether it needs the pair list, how
    it fuses, a kwargs view and validated overrides. A new method is one module holding its settings
    class (with ``fuse``) and one line in ``presets.SETTINGS_CLASSES``."""

    method: ClassVar[str]
    needs_pairs: ClassVar[bool]
    # every method drops the depths below a confidence threshold first (a dataclass field of each class)
    conf_threshold: float

    def fuse(self, inputs: FusionInputs, pairs: list[list[int]] | None) -> tuple[np.ndarray, np.ndarray]:
        """Fuse checked inputs (``FusionInputs``) with these settings: points [N,3] float32, colors
        [N,3] uint8. ``pairs``: per view its source view indices (checked; None only where
        ``needs_pairs`` is false)."""
        raise NotImplementedError

    def as_kwargs(self) -> dict[str, object]:
        return asdict(self)  # type: ignore[call-overload]

    def with_overrides(self: _M, **overrides: Any) -> _M:
        """A copy with the non-None ``overrides`` replacing fields; a key the method lacks is an error."""
        return self.override({k: v for k, v in overrides.items() if v is not None})

    def override(self: _M, overrides: Mapping[str, Any], preset: str | None = None) -> _M:
        """A copy with ``overrides`` replacing fields (a None value keeps the field); every key must be a
        field of the method. ``preset``: the overrides are that preset's config ``fusion_overrides``
        (the error names them so)."""
        allowed = sorted(self.as_kwargs())
        unknown = sorted(set(overrides) - set(allowed))
        if unknown and preset is not None:
            raise ValueError(f"unknown fusion_overrides {unknown} for preset {preset!r}; allowed {allowed}")
        if unknown:
            raise ValueError(
                f"fusion: {unknown} do not apply to the {self.method} method; its settings are {allowed}"
            )
        given = {k: v for k, v in overrides.items() if v is not None}
        return dataclasses.replace(self, **given)  # type: ignore[type-var]
