"""The paper-table collector: published CSVs, job records, aggregation over seeds, output files."""

from __future__ import annotations

import csv
import json
import re
import statistics
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from mscvp_lit.tables.__main__ import main as tables_main
from mscvp_lit.tables.collect import collect, to_csv_text, to_markdown
from mscvp_lit.tables.paper import (
    METRICS,
    PAPER_TABLES_DIR,
    PaperTableError,
    available_tables,
    load_paper_table,
)
from mscvp_lit.tables.runs import read_job, read_sweep

REPO = Path(__file__).resolve().parents[1]
PAPER_DIR = PAPER_TABLES_DIR


def make_job(
    sweep: Path,
    name: str,
    experiment: str,
    seed: int = 42,
    metrics: dict[str, float | None] | None = None,
    status: str | None = "ok",
    overrides: list[str] | None = None,
    **top_level: object,
) -> Path:
    """A job dir as the app leaves it: .hydra/config.yaml + overrides.yaml (+ metrics.json unless status None)."""
    job = sweep / name
    (job / ".hydra").mkdir(parents=True)
    OmegaConf.save(
        OmegaConf.create({"experiment_name": experiment, "seed": seed}), job / ".hydra" / "config.yaml"
    )
    OmegaConf.save(
        OmegaConf.create([f"experiment={experiment}", f"seed={seed}", *(overrides or [])]),
        job / ".hydra" / "overrides.yaml",
    )
    if status is not None:
        payload = {
            "experiment": experiment,
            "seed": seed,
            "status": status,
            "error": None if status == "ok" else "RuntimeError: boom",
            "metrics": metrics or {},
            "wall_time_s": 1.0,
            "peak_memory_bytes": 0,
            "peak_memory_kind": "cuda",
            "test_seconds_per_view": None,
            "test_num_levels": 6,
            "config_overrides": [],
        }
        payload.update(top_level)
        (job / "metrics.json").write_text(json.dumps(payload))
    return job


def cloud_metrics(acc: float, comp: float, mae: float = 1.0) -> dict[str, float | None]:
    return {"test/acc": acc, "test/comp": comp, "test/overall": (acc + comp) / 2, "test/mae": mae}


# ----------------------------------------------------------------------------- published tables


@pytest.mark.parametrize("name", ["table1", "table2", "table3", "table4"])
def test_every_paper_row_names_an_existing_experiment(name: str) -> None:
    table = load_paper_table(name, PAPER_DIR)
    assert table.experiments, f"{name} reproduces no row"
    for experiment in table.experiments:
        assert (REPO / "conf" / "experiment" / f"{experiment}.yaml").is_file(), experiment
    assert set(table.metric_columns) >= {"acc", "comp", "overall"}


def test_available_tables_lists_the_four_paper_tables() -> None:
    assert available_tables(PAPER_DIR) == ["table1", "table2", "table3", "table4"]


# The published numbers are stated three times in the project: the package's CSVs (what the collector
# compares with), each row's experiment file ("# Published (DTU, mm): ...") and experiments/README.md
# ("Published numbers"). A typo in any one of them fails here.
PUBLISHED_COMMENT = re.compile(r"^# Published \(DTU, mm\): (.*)$", re.MULTILINE)
EXPERIMENTS_README = REPO / "experiments" / "README.md"


def _published_in_experiment_file(experiment: str) -> dict[str, float]:
    text = (REPO / "conf" / "experiment" / f"{experiment}.yaml").read_text()
    match = PUBLISHED_COMMENT.search(text)
    assert match, f"conf/experiment/{experiment}.yaml states no published numbers"
    stated = match.group(1)
    numbers = {name: float(value) for name, value in re.findall(r"\b(acc|comp|overall) (\d+\.\d+)", stated)}
    if (mem := re.search(r"mem (\d+) MB", stated)) is not None:
        numbers["mem_mb"] = float(mem.group(1))
    if (runtime := re.search(r"runtime (\d+\.\d+) s", stated)) is not None:
        numbers["runtime_s"] = float(runtime.group(1))
    return numbers


@pytest.mark.parametrize("name", ["table1", "table2", "table3", "table4"])
def test_published_numbers_match_each_rows_experiment_file(name: str) -> None:
    for row in load_paper_table(name, PAPER_DIR).rows:
        if row.experiment is None:
            continue
        expected = {k: v for k, v in row.published.items() if v is not None}
        assert _published_in_experiment_file(row.experiment) == expected, row.experiment


def _readme_table(title: str) -> list[list[str]]:
    """The markdown table after ``title`` in experiments/README.md "Published numbers", header dropped."""
    text = EXPERIMENTS_README.read_text()
    section = text[text.index("## Published numbers") :]
    block = section[section.index(title) :].split("\n\n", 2)[1]
    lines = [line for line in block.splitlines() if line.startswith("|")][2:]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]


def _number_or_none(cell: str) -> float | None:
    return float(cell) if cell else None


@pytest.mark.parametrize(("name", "label"), [("table2", "strategies"), ("table3", "method")])
def test_published_numbers_match_experiments_readme(name: str, label: str) -> None:
    table = load_paper_table(name, PAPER_DIR)
    rows = _readme_table(f"Table {name[-1]} (")
    assert len(rows) == len(table.rows)
    for cells, row in zip(rows, table.rows):
        assert cells[0].replace("^", "") == row.descriptors[label]  # README writes U^2Net
        assert [float(c) for c in cells[-3:]] == [row.published[c] for c in ("acc", "comp", "overall")]


def test_table4_published_numbers_match_experiments_readme() -> None:
    table = load_paper_table("table4", PAPER_DIR)
    rows = _readme_table("Table 4 (")
    assert len(rows) == len(table.rows) == 8
    for cells, row in zip(rows, table.rows):
        train, evaluation, levels, mem, runtime, acc, comp, overall = cells
        assert (row.descriptors["coarsest_train"], row.descriptors["coarsest_eval"]) == (train, evaluation)
        assert row.descriptors["levels_eval"] == levels
        assert row.published["mem_mb"] == _number_or_none(mem)
        assert row.published["runtime_s"] == _number_or_none(runtime)
        assert [row.published[c] for c in ("acc", "comp", "overall")] == [
            float(acc),
            float(comp),
            float(overall),
        ]


def test_table1_ours_matches_experiments_readme() -> None:
    text = EXPERIMENTS_README.read_text()
    line = next(line for line in text.splitlines() if line.startswith("Table 1 ("))
    ours = tuple(float(v) for v in re.search(r"Ours acc (\S+), comp (\S+), overall (\S+?) ", line).groups())
    row = next(r for r in load_paper_table("table1", PAPER_DIR).rows if r.experiment == "main_dtu")
    assert (row.published["acc"], row.published["comp"], row.published["overall"]) == ours


def test_malformed_paper_csv_names_file_and_line(tmp_path: Path) -> None:
    (tmp_path / "t.csv").write_text("experiment,method,acc\nrow_a,A,0.3\nrow_b,B,zero\n")
    with pytest.raises(PaperTableError, match=r"t\.csv:3: column 'acc' must be a number"):
        load_paper_table("t", tmp_path)
    (tmp_path / "u.csv").write_text("method,acc\nA,0.3\n")
    with pytest.raises(PaperTableError, match="'experiment' column"):
        load_paper_table("u", tmp_path)
    (tmp_path / "v.csv").write_text("experiment,acc\nrow_a,0.3\nrow_a,0.4\n")
    with pytest.raises(PaperTableError, match="appears twice"):
        load_paper_table("v", tmp_path)
    with pytest.raises(PaperTableError, match="does not exist"):
        load_paper_table("absent", tmp_path)


# ----------------------------------------------------------------------------- job records


def test_job_without_metrics_is_missing_and_broken_metrics_is_failed(tmp_path: Path) -> None:
    missing = read_job(make_job(tmp_path, "a", "ablation_ms", status=None))
    assert missing.status == "missing"
    assert missing.experiment == "ablation_ms"
    broken_dir = make_job(tmp_path, "b", "ablation_ms", status=None)
    (broken_dir / "metrics.json").write_text("{not json")
    broken = read_job(broken_dir)
    assert broken.status == "failed"
    assert "unreadable" in (broken.error or "")
    failed = read_job(make_job(tmp_path, "c", "ablation_ms", status="failed"))
    assert (failed.status, failed.error) == ("failed", "RuntimeError: boom")
    assert failed.value("test/acc") is None


def test_read_sweep_skips_submitit_folder(tmp_path: Path) -> None:
    make_job(tmp_path, "0_ablation_ms_seed42", "ablation_ms", metrics=cloud_metrics(0.3, 0.4))
    make_job(tmp_path / ".submitit", "123", "ablation_ms", metrics=cloud_metrics(0.3, 0.4))
    jobs = read_sweep(tmp_path)
    assert [job.job_dir.name for job in jobs] == ["0_ablation_ms_seed42"]


# ----------------------------------------------------------------------------- aggregation


def test_seeds_are_summarised_as_mean_and_sample_std(tmp_path: Path) -> None:
    accs = [0.30, 0.33, 0.35]
    for seed, acc in zip((1, 2, 3), accs):
        make_job(
            tmp_path, f"{seed}_ablation_ours", "ablation_ours", seed=seed, metrics=cloud_metrics(acc, 0.2)
        )
    table = collect(load_paper_table("table3", PAPER_DIR), read_sweep(tmp_path))
    ours = next(row for row in table.rows if row.paper.experiment == "ablation_ours")
    cell = ours.cells["acc"]
    assert cell.n == 3
    assert cell.mean == pytest.approx(statistics.fmean(accs))
    assert cell.std == pytest.approx(statistics.stdev(accs))
    assert cell.text(3) == f"{statistics.fmean(accs):.3f} ± {statistics.stdev(accs):.3f}"
    # equal values over seeds: zero spread, still shown
    assert ours.cells["comp"].text(3) == "0.200 ± 0.000"
    other = next(row for row in table.rows if row.paper.experiment == "ablation_cvp")
    assert other.status == "missing"
    assert all(cell.text(3) == "missing" for cell in other.cells.values())


def test_failed_and_missing_jobs_never_show_numbers(tmp_path: Path) -> None:
    make_job(tmp_path, "0", "ablation_cvp", status="failed")
    make_job(tmp_path, "1", "ablation_ms", status=None)
    make_job(tmp_path, "2", "ablation_u2net", seed=1, metrics=cloud_metrics(0.31, 0.41))
    make_job(tmp_path, "3", "ablation_u2net", seed=2, status="failed")
    make_job(tmp_path, "4", "ablation_ms_auf", metrics={"test/mae": 2.5, "test/acc": None})
    table = collect(load_paper_table("table3", PAPER_DIR), read_sweep(tmp_path))
    by_name = {row.paper.experiment: row for row in table.rows}
    assert by_name["ablation_cvp"].status == "failed"
    assert {c.text(3) for c in by_name["ablation_cvp"].cells.values()} == {"failed"}
    assert by_name["ablation_ms"].status == "missing"
    assert {c.text(3) for c in by_name["ablation_ms"].cells.values()} == {"missing"}
    partial = by_name["ablation_u2net"]
    assert partial.status == "partial"
    assert partial.cells["acc"].text(3) == "0.310"
    assert partial.cells["acc"].n == 1
    # a finished job without point-cloud metrics: n/a, its depth metric still shows
    assert by_name["ablation_ms_auf"].cells["acc"].text(3) == "n/a"
    assert by_name["ablation_ms_auf"].cells["mae"].text(3) == "2.500"
    markdown = to_markdown(table)
    assert "| CVP (baseline) |" in markdown
    assert "ablation_cvp seed 42: failed (RuntimeError: boom)" in markdown
    assert "1 ok, 1 failed" in markdown


def test_memory_and_runtime_columns_of_table4(tmp_path: Path) -> None:
    make_job(
        tmp_path,
        "table4_eval_40x32_50x37_seed42",
        "table4_eval_40x32_50x37",
        metrics=cloud_metrics(0.38, 0.28),
        peak_memory_bytes=7000 * 2**20,
        test_seconds_per_view=2.5,
    )
    make_job(tmp_path, "table4_train_40x32_seed42", "table4_train_40x32", metrics={"val/mae": 3.0})
    table = collect(load_paper_table("table4", PAPER_DIR), read_sweep(tmp_path))
    row = next(r for r in table.rows if r.paper.experiment == "table4_eval_40x32_50x37")
    assert row.cells["mem_mb"].mean == pytest.approx(7000.0)
    assert row.cells["runtime_s"].mean == pytest.approx(2.5)
    assert row.paper.published["mem_mb"] == 7863
    # the training job is not a row; it is listed below the table
    assert [job.experiment for job in table.other_jobs] == ["table4_train_40x32"]
    markdown = to_markdown(table)
    header = markdown.splitlines()[2]
    assert "mem. (MB) paper | mem. (MB) ours" in header
    assert "| 7863 | 7000 |" in markdown


def test_runs_with_extra_overrides_become_separate_rows(tmp_path: Path) -> None:
    smoke = ["debug=smoke"]
    make_job(tmp_path, "0", "ablation_ms", metrics=cloud_metrics(0.3, 0.3), overrides=smoke)
    make_job(
        tmp_path,
        "1",
        "ablation_ms",
        metrics=cloud_metrics(0.5, 0.5),
        overrides=[*smoke, "model/loss=released"],
    )
    make_job(tmp_path, "2", "ablation_cvp", metrics=cloud_metrics(0.4, 0.4), overrides=smoke)
    table = collect(load_paper_table("table3", PAPER_DIR), read_sweep(tmp_path))
    rows = [row for row in table.rows if row.paper.experiment == "ablation_ms"]
    assert [row.variant for row in rows] == [(), ("model/loss=released",)]
    assert [row.cells["acc"].mean for row in rows] == [pytest.approx(0.3), pytest.approx(0.5)]
    # an override shared by every run is reported once, not as a variant
    assert table.common_overrides == ("debug=smoke",)
    markdown = to_markdown(table)
    assert "overrides of every run: debug=smoke" in markdown
    assert "| ablation_ms [model/loss=released] |" in markdown
    assert "| ablation_cvp |" in markdown


def test_csv_has_one_line_per_row_with_paper_and_reproduced_values(tmp_path: Path) -> None:
    make_job(tmp_path, "0", "strategy_dhs1", metrics=cloud_metrics(0.45, 0.36))
    table = collect(load_paper_table("table2", PAPER_DIR), read_sweep(tmp_path))
    lines = list(csv.DictReader(to_csv_text(table).splitlines()))
    assert [line["experiment"] for line in lines] == load_paper_table("table2", PAPER_DIR).experiments
    first = lines[0]
    assert (first["status"], first["runs_ok"], first["seeds"]) == ("ok", "1", "42")
    assert float(first["acc_paper"]) == 0.444
    assert float(first["acc_mean"]) == pytest.approx(0.45)
    assert first["acc_std"] == ""
    assert lines[1]["status"] == "missing"
    assert (lines[1]["acc_mean"], lines[1]["acc_status"]) == ("", "missing")


def test_every_metric_column_reads_a_known_source() -> None:
    for metric in METRICS.values():
        assert metric.top_level or metric.key.startswith("test/")


# ----------------------------------------------------------------------------- command line


def test_cli_writes_table_csv_and_infers_the_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    make_job(tmp_path, "0_ablation_cvp_seed42", "ablation_cvp", metrics=cloud_metrics(0.3, 0.4))
    assert tables_main(["collect", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("### Table 3")
    lines = list(csv.DictReader((tmp_path / "table3.csv").read_text().splitlines()))
    assert len(lines) == 6
    assert not list(tmp_path.glob(".table3.csv.*")), "temporary file left behind"
    # another table of the same sweep dir goes to its own file; the first stays as it was
    first = (tmp_path / "table3.csv").read_text()
    assert tables_main(["collect", str(tmp_path), "--table", "table4"]) == 0
    assert (tmp_path / "table4.csv").is_file() and (tmp_path / "table3.csv").read_text() == first


def test_cli_uses_the_sweeps_table_choice(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    make_job(tmp_path, "table4_train_40x32_seed42", "table4_train_40x32", metrics={})
    OmegaConf.save(
        OmegaConf.create({"hydra": {"runtime": {"choices": {"table": "table4_train"}}}}),
        tmp_path / "multirun.yaml",
    )
    assert tables_main(["collect", str(tmp_path), "--output", str(tmp_path / "t4.csv")]) == 0
    assert capsys.readouterr().out.startswith("### Table 4")
    assert len((tmp_path / "t4.csv").read_text().splitlines()) == 1 + 8


def test_cli_errors_are_readable(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert tables_main(["collect", str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err
    make_job(tmp_path, "0", "not_a_paper_row", metrics={})
    assert tables_main(["collect", str(tmp_path)]) == 2
    assert "pass --table" in capsys.readouterr().err
    assert tables_main(["collect", str(tmp_path), "--table", "table9"]) == 2
    assert "unknown table 'table9'" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.csv"))
