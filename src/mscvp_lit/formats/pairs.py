"""MVSNet pair files (``pair.txt``: each view's source views with scores): read (validated), write."""

from __future__ import annotations

import os
from pathlib import Path

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats.atomic import atomic_open


def read_pair_file(path: str | os.PathLike[str]) -> dict[int, list[tuple[int, float]]]:
    """Read an MVSNet pair.txt: view id -> [(source id, score), ...] best first, in file order.

    Checks the view count, duplicate reference ids, the source count on each line, that no view is its
    own source and that no source is listed twice. Raises :class:`DataFormatError` naming the file and line.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise DataFormatError(path, f"cannot read pair file ({err})") from err
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip()]
    if not lines:
        raise DataFormatError(path, "empty pair file")

    def integer(line_no: int, token: str, what: str) -> int:
        try:
            return int(token)
        except ValueError as err:
            raise DataFormatError(path, f"{what}: expected an integer, got {token!r}", line=line_no) from err

    first_no, first = lines[0]
    fields = first.split()
    if len(fields) != 1:
        raise DataFormatError(path, f"first line must hold the number of views, got {first.strip()!r}", 1)
    num_views = integer(first_no, fields[0], "number of views")
    if num_views <= 0:
        raise DataFormatError(path, f"number of views must be positive, got {num_views}", line=first_no)
    if len(lines) - 1 != 2 * num_views:
        raise DataFormatError(
            path, f"header says {num_views} views ({2 * num_views} lines), found {len(lines) - 1} lines"
        )
    pairs: dict[int, list[tuple[int, float]]] = {}
    for k in range(num_views):
        ref_no, ref_line = lines[1 + 2 * k]
        ref_fields = ref_line.split()
        if len(ref_fields) != 1:
            raise DataFormatError(path, f"expected one view id, got {ref_line.strip()!r}", line=ref_no)
        ref = integer(ref_no, ref_fields[0], "view id")
        if ref < 0:
            raise DataFormatError(path, f"negative view id {ref}", line=ref_no)
        if ref in pairs:
            raise DataFormatError(path, f"view {ref} listed twice", line=ref_no)
        src_no, src_line = lines[2 + 2 * k]
        tokens = src_line.split()
        count = integer(src_no, tokens[0], "number of sources")
        if count < 0 or len(tokens) != 1 + 2 * count:
            raise DataFormatError(
                path,
                f"view {ref}: says {count} sources, which needs {1 + 2 * count} fields, found {len(tokens)}",
                line=src_no,
            )
        sources: list[tuple[int, float]] = []
        for j in range(count):
            src = integer(src_no, tokens[1 + 2 * j], "source view id")
            try:
                score = float(tokens[2 + 2 * j])
            except ValueError as err:
                raise DataFormatError(path, f"bad score {tokens[2 + 2 * j]!r}", line=src_no) from err
            if src == ref:
                raise DataFormatError(path, f"view {ref} lists itself as a source", line=src_no)
            if src < 0:
                raise DataFormatError(path, f"negative source view id {src}", line=src_no)
            if any(src == seen for seen, _ in sources):
                raise DataFormatError(path, f"view {ref} lists source view {src} twice", line=src_no)
            sources.append((src, score))
        pairs[ref] = sources
    return pairs


def pair_line_numbers(path: str | os.PathLike[str]) -> dict[int, int]:
    """Line number (1-based) of the source line of every view in a valid pair.txt, for error messages."""
    lines = [(i + 1, line) for i, line in enumerate(Path(path).read_text().splitlines()) if line.strip()]
    return {int(lines[1 + 2 * k][1]): lines[2 + 2 * k][0] for k in range((len(lines) - 1) // 2)}


def write_pair_file(path: str | os.PathLike[str], pairs: dict[int, list[tuple[int, float]]]) -> None:
    """Write an MVSNet pair.txt atomically (views in dict order, sources in list order)."""
    rows = [str(len(pairs))]
    for ref, sources in pairs.items():
        rows.append(str(ref))
        rows.append(" ".join([str(len(sources))] + [f"{src} {score:.4f}" for src, score in sources]))
    with atomic_open(path, "w") as handle:
        handle.write("\n".join(rows) + "\n")
