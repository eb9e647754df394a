"""Per-stage wall time of a ``PyramidMVSNet`` forward, measured from outside the network.

:func:`timed_stages` wraps the network's stage boundaries (instance attributes shadowing its methods and
its submodules' ``forward``, restored on exit; nothing in the network changes) in :class:`StageTimer`
regions, each also a ``torch.profiler.record_function`` label. Regions nest; every stage gets its
*exclusive* time, so the stages add up to the whole:

- ``features``: ``extract_features`` (image pyramid, feature extractor in bands, every view and level);
- ``hypotheses``: the plan's hypothesis strategies (DHS1 / DHS2 / DHS3);
- ``warping``: the projection matrices and ``HomographyWarper.sample`` (grids, ``grid_sample``);
- ``cost volume``: the cost aggregation (GWC) and the executor's assembly of the warped row chunks;
- ``unets``: the 3D UNets (``Executor.regularize``, in whole volumes with batch-statistics BatchNorm);
- ``auf``: the AUF head;
- ``depth regression``: the rest of each level (softmax over hypotheses, the depth expectation, the
  unseen-pixel fill);
- ``confidence and rest``: the rest of the forward (photometric confidence, per-level cameras, the
  unseen fraction), i.e. the outermost region minus everything above.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import torch

from mscvp_lit.models.components.hypotheses import HypothesisStrategy
from mscvp_lit.models.network import PyramidMVSNet

NETWORK_STAGES = (
    "features",
    "hypotheses",
    "warping",
    "cost volume",
    "unets",
    "auf",
    "depth regression",
    "confidence and rest",
)
# the outermost region of a profiled forward: what no inner stage claims
OUTER_STAGE = "confidence and rest"


@dataclass
class StageTimer:
    """Exclusive wall seconds per label (``totals``) and per (pyramid level, label) (``by_level``), and
    the same in process CPU seconds, all threads (``cpu_totals``, ``cpu_by_level``)."""

    totals: dict[str, float] = field(default_factory=dict)
    cpu_totals: dict[str, float] = field(default_factory=dict)
    by_level: dict[int, dict[str, float]] = field(default_factory=dict)
    cpu_by_level: dict[int, dict[str, float]] = field(default_factory=dict)
    level: int | None = None
    _children: list[list[float]] = field(default_factory=list)

    @contextlib.contextmanager
    def region(self, label: str) -> Iterator[None]:
        """Time the block under ``label``, minus the time of the regions opened inside it."""
        self._children.append([0.0, 0.0])
        start, start_cpu = time.perf_counter(), time.process_time()
        try:
            with torch.profiler.record_function(label):
                yield
        finally:
            elapsed, elapsed_cpu = time.perf_counter() - start, time.process_time() - start_cpu
            children, children_cpu = self._children.pop()
            if self._children:
                self._children[-1][0] += elapsed
                self._children[-1][1] += elapsed_cpu
            own, own_cpu = elapsed - children, elapsed_cpu - children_cpu
            self.totals[label] = self.totals.get(label, 0.0) + own
            self.cpu_totals[label] = self.cpu_totals.get(label, 0.0) + own_cpu
            if self.level is not None:
                level = self.by_level.setdefault(self.level, {})
                level[label] = level.get(label, 0.0) + own
                level_cpu = self.cpu_by_level.setdefault(self.level, {})
                level_cpu[label] = level_cpu.get(label, 0.0) + own_cpu


def _timed(
    timer: StageTimer, label: str, fn: Callable[..., Any], level: Callable[..., int] | None = None
) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if level is None:
            with timer.region(label):
                return fn(*args, **kwargs)
        outer, timer.level = timer.level, level(*args, **kwargs)
        try:
            with timer.region(label):
                return fn(*args, **kwargs)
        finally:
            timer.level = outer

    return wrapper


@contextlib.contextmanager
def timed_stages(net: PyramidMVSNet, timer: StageTimer) -> Iterator[StageTimer]:
    """Within the block, ``net``'s stages report to ``timer`` (see the module docstring)."""
    executor = net._executor  # replaced when net.execution is assigned: wrap the current one
    targets: list[tuple[Any, str, str, Callable[..., int] | None]] = [
        (net, "extract_features", "features", None),
        (net, "_stage", "depth regression", lambda ctx, *_args, **_kw: ctx.stage),
        (net.warping, "projection", "warping", None),
        (net.warping, "sample", "warping", None),
        (executor, "cost", "cost volume", None),
        (net.cost_volume, "forward", "cost volume", None),
        (executor, "regularize", "unets", None),
    ]
    targets += [
        (m, "forward", "hypotheses", None) for m in net.modules() if isinstance(m, HypothesisStrategy)
    ]
    if net.auf is not None:
        targets.append((net.auf, "forward", "auf", None))
    patched: list[tuple[Any, str, bool, Any]] = []
    try:
        for obj, name, label, level in targets:
            own = name in vars(obj)
            original = vars(obj)[name] if own else None
            object.__setattr__(obj, name, _timed(timer, label, getattr(obj, name), level))
            patched.append((obj, name, own, original))
        yield timer
    finally:
        for obj, name, own, original in reversed(patched):
            if own:
                object.__setattr__(obj, name, original)
            else:
                object.__delattr__(obj, name)


def top_ops(fn: Callable[[], Any], count: int = 10) -> list[dict[str, Any]]:
    """The ``count`` operators with the most self CPU time in one call of ``fn`` (``torch.profiler``).

    ``self_seconds`` is the time in the operator itself on the calling thread (its intra-op threads
    run meanwhile), ``share`` its part of the profiled call's wall time.
    """
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        start = time.perf_counter()
        fn()
        wall = time.perf_counter() - start
    events = [e for e in prof.key_averages() if e.key not in (*NETWORK_STAGES, "fusion")]
    events.sort(key=lambda e: e.self_cpu_time_total, reverse=True)
    return [
        {
            "name": e.key,
            "self_seconds": e.self_cpu_time_total / 1e6,
            "share": e.self_cpu_time_total / 1e6 / wall,
            "calls": e.count,
        }
        for e in events[:count]
    ]
