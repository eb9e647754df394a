"""Print the source-view ablations of a training run as one Markdown table, a row per checkpoint.

``python scripts/ablation_table.py LABEL=DIR [LABEL=DIR ...]``: every ``DIR/*.json`` written by
``python -m mscvp_lit.diagnose sources --json``, sorted by name (``step000500.json``, ...).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def rows(label: str, folder: Path) -> list[str]:
    lines = []
    for path in sorted(folder.glob("*.json")):
        result = json.loads(path.read_text())
        modes = result["modes"]
        entropy = ", ".join(f"{stage['entropy']:.2f}" for stage in modes["true"]["stages"])
        cells = [
            label,
            path.stem,
            f"{modes['true']['mae']:.0f}",
            f"{modes['wrong']['mae']:.0f}",
            f"{modes['no_parallax']['mae']:.0f}",
            f"{100 * result['gain_over_wrong']:.1f} %",
            "yes" if result["uses_sources"] else "no",
            entropy,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if not lines:
        lines.append(f"| {label} | no ablation JSON in {folder} | | | | | | |")
    return lines


def main(argv: list[str]) -> int:
    if not argv or any("=" not in arg for arg in argv):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    print(
        "| recipe | checkpoint | true | wrong | no parallax | gain | uses sources | val entropy per stage |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for arg in argv:
        label, folder = arg.split("=", 1)
        print("\n".join(rows(label, Path(folder))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
