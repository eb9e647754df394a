"""A fusion setting is declared once, by the methods' settings dataclasses (``presets.SETTINGS_CLASSES``): the keywords of
``fuse``, the options of the re-fuse command, the config comment and the README agree with them, and
the preset values are stated only by the code (the README table is checked against it)."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import REPO, SUBPROCESS_TIMEOUT_S, cli_env, run_cli
from mscvp_lit.export import ScanFusion
from mscvp_lit.fusion import FUSION_PRESETS, FusibileSettings, FusionThresholds, fuse, fusion_preset
from mscvp_lit.fusion.presets import setting_flags, setting_names

FUSION = REPO / "src" / "mscvp_lit" / "fusion"
METHODS = {"geometric": FusionThresholds, "fusibile": FusibileSettings}


def fields(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def package_imports(path: Path) -> set[str]:
    """``mscvp_lit.*`` modules a file imports, anywhere in it (function-level imports included)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("mscvp_lit"):
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("mscvp_lit"))
    return found


def test_fusion_modules_import_each_other_without_a_cycle_and_not_export() -> None:
    graph = {f"mscvp_lit.fusion.{p.stem}": package_imports(p) for p in FUSION.glob("*.py")}
    assert not any(m.startswith("mscvp_lit.export") for deps in graph.values() for m in deps)
    inner = {m: {d for d in deps if d in graph} for m, deps in graph.items()}
    assert "mscvp_lit.fusion.consistency" in inner["mscvp_lit.fusion.presets"]  # the graph is read

    def reaches(start: str, target: str, seen: set[str]) -> bool:
        return any(d == target or (d not in seen and reaches(d, target, seen | {d})) for d in inner[start])

    cycles = sorted(m for m in inner if reaches(m, m, {m}))
    assert cycles == [], f"import cycle through {cycles}"


def test_fuse_keywords_are_the_settings() -> None:
    params = list(inspect.signature(fuse).parameters.values())
    after = params[[p.name for p in params].index("preset") + 1 :]
    assert [p.name for p in after] == list(setting_names())
    assert all(p.kind is p.KEYWORD_ONLY and p.default is None for p in after)
    assert setting_names()[:4] == ("conf_threshold", "reproj_px", "rel_depth", "min_views")


def test_fuse_docstring_lists_each_methods_settings() -> None:
    doc = " ".join((fuse.__doc__ or "").split())
    for method, cls in METHODS.items():
        listed = re.search(rf"{method}: ([a-z_, ]+?)[;)]", doc)
        assert listed is not None, method
        assert listed.group(1).split(", ") == fields(cls)


def test_every_keyword_reaches_the_settings() -> None:
    # fuse passes its keywords on by name: a keyword missing from that hand-over would be ignored
    captured = {}

    def settings_of(preset: str, **overrides: object) -> None:
        captured.update(overrides)
        raise StopIteration

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr("mscvp_lit.fusion.api.fusion_settings", settings_of)
        values = {name: object() for name in setting_names()}
        with pytest.raises(StopIteration):
            fuse(None, None, None, None, None, **values)  # type: ignore[arg-type]
    assert captured == values


def test_cli_options_come_from_the_settings() -> None:
    completed = run_cli("--help", module="mscvp_lit.export")
    assert completed.returncode == 0, completed.stderr
    options = re.findall(r"--([a-z-]+) [A-Z_]+\n\s+(.+)", completed.stdout)
    flags = setting_flags()
    assert list(flags) == [
        "conf_threshold",
        "reproj_px",
        "rel_depth",
        "min_views",
        "disp_threshold",
        "image_rows",
    ]
    for name, flag in flags.items():
        assert (name.replace("_", "-"), flag.help.split(" (")[0]) in {
            (o, h.split(" (")[0]) for o, h in options
        }
    assert all(name in setting_names() for name in flags)


def test_old_refuse_command_names_the_new_one() -> None:
    completed = subprocess.run(
        [sys.executable, "-m", "mscvp_lit.fusion", "--run-dir", "RUN"],
        cwd=REPO,
        env=cli_env(),
        capture_output=True,
        text=True,
        timeout=SUBPROCESS_TIMEOUT_S,
    )
    assert completed.returncode == 2
    assert "python -m mscvp_lit.export --run-dir RUN" in completed.stderr


def test_override_keys_are_checked_by_the_settings() -> None:
    # the config path (ScanFusion) and the keyword path (with_overrides) share the settings' check
    with pytest.raises(ValueError, match=r"unknown fusion_overrides \['reproj_px'\] for preset 'fusibile'"):
        ScanFusion.from_config("fusibile", {"reproj_px": None})
    with pytest.raises(ValueError, match=r"\['reproj_px'\] do not apply to the fusibile method"):
        fusion_preset("fusibile").with_overrides(reproj_px=1.0)
    assert fusion_preset("fusibile").with_overrides(reproj_px=None) == FUSION_PRESETS["fusibile"]
    dynamic = ScanFusion.from_config("dynamic", {"min_views": [1] * 9, "conf_threshold": None})
    assert dynamic.settings.min_views == (1,) * 9
    assert dynamic.settings.conf_threshold == FUSION_PRESETS["dynamic"].conf_threshold


def test_config_comment_names_the_presets_and_settings() -> None:
    text = (REPO / "conf" / "callbacks" / "test_export.yaml").read_text()
    presets = re.search(r"#\s+geometric: ([a-z, ]+) \| fusibile: ([a-z, ]+?)(?: \(|$)", text, re.M)
    assert presets is not None
    for method, names in zip(METHODS, presets.groups(), strict=True):
        expected = [n for n, s in FUSION_PRESETS.items() if s.method == method]
        assert sorted(names.split(", ")) == sorted(expected), method
    for method, cls in METHODS.items():
        listed = re.search(rf"^\s*#\s+{method}: ([a-z_, ]+)$", text, re.M)
        assert listed is not None, method
        assert listed.group(1).split(", ") == fields(cls)


def _value(value: object) -> str:
    if isinstance(value, tuple):
        return f"{value[0]:g} .. {value[-1]:g}"
    if isinstance(value, bool) or value is None:
        return str(value).lower() if value is not None else "null"
    return f"{value:g}"


def preset_table() -> str:
    """The README's table of the presets, from ``FUSION_PRESETS``."""
    names = setting_names()
    rows = ["| preset | method | " + " | ".join(f"`{n}`" for n in names) + " |"]
    rows.append("|" + " --- |" * (len(names) + 2))
    for preset, settings in FUSION_PRESETS.items():
        values = settings.as_kwargs()
        cells = [_value(values[n]) if n in values else "" for n in names]
        rows.append(f"| `{preset}` | {settings.method} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def test_readme_table_states_the_presets_of_the_code() -> None:
    readme = (REPO / "README.md").read_text()
    table = preset_table()
    assert table.count("\n") == len(FUSION_PRESETS) + 1
    assert table in readme, f"README.md 'Fusion presets': replace the table with\n{table}"


def test_a_settings_object_fuses_itself_through_fuse_with() -> None:
    """``fuse_with`` dispatches on the settings object alone: a new method needs no change there."""
    import numpy as np
    import torch

    from mscvp_lit.fusion import fuse_with, prepare_inputs
    from mscvp_lit.fusion.settings import MethodSettings

    calls = []

    @dataclasses.dataclass(frozen=True)
    class EveryPixel(MethodSettings):
        method = "every_pixel"
        needs_pairs = True
        conf_threshold: float = 0.0

        def fuse(self, inputs, pairs):  # type: ignore[no-untyped-def]
            calls.append(pairs)
            points = inputs.depths.reshape(-1, 1).repeat(1, 3).cpu().numpy().astype(np.float32)
            return points, np.zeros_like(points, dtype=np.uint8)

    depths = torch.full((2, 3, 4), 5.0)
    inputs = prepare_inputs(
        depths, torch.ones(2, 3, 4), torch.eye(3).expand(2, 3, 3), torch.eye(4).expand(2, 4, 4), None
    )
    points, _ = fuse_with(EveryPixel(), inputs, [[1], [0]])
    assert calls == [[[1], [0]]] and points.shape == (24, 3)
    with pytest.raises(ValueError, match="the every_pixel method needs pairs"):
        fuse_with(EveryPixel(), inputs, None)
    with pytest.raises(ValueError, match="preset 'cvp' needs pairs"):
        fuse_with(fusion_preset("cvp"), inputs, None, preset="cvp")
    with pytest.raises(ValueError, match=r"pairs\[0\] names source index 7"):
        fuse_with(EveryPixel(), inputs, [[7], [0]])
