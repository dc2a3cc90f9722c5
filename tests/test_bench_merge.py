"""``halffold bench --merge``: a new run's records into a published results directory."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from halffold.bench import check, records
from halffold.cli import main

FOLDS = ["train-00", "cloth-00-0"]


def _bench(out: Path, agent: str) -> None:
    assert main(["bench", "--out", str(out), "--agents", agent, "--folds", *FOLDS, "--quiet", "--no-plot"]) == 0


@pytest.fixture()
def runs(tmp_path: Path) -> tuple[Path, Path]:
    published, new = tmp_path / "published", tmp_path / "new"
    _bench(published, "random")
    _bench(new, "triangular")
    return published, new


def test_merge_copies_records_with_the_note_and_logs_the_command(
    runs: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    published, new = runs
    argv = ["bench", "--merge", str(new), "--out", str(published), "--note", "scripted, for the test"]
    assert main(argv) == 0
    assert "2 records merged" in capsys.readouterr().err
    merged = [r for r in records.iter_records(published) if r["agent"] == "triangular"]
    assert len(merged) == 2 and {r["note"] for r in merged} == {"scripted, for the test"}
    for r in merged:  # the record as the run wrote it, plus the note
        original = records.read(records.record_path(new, r["track"], r["agent"], r["fold"]))
        assert {k: v for k, v in r.items() if k != "note"} == original
    manifest = json.loads((published / "bench.json").read_text())
    assert [a["label"] for a in manifest["agents"]] == ["random", "triangular"]
    # The new command names the published directory's --out: its commands, in order, rebuild it.
    assert manifest["commands"][-1].startswith(f"halffold bench --preset quick --out {published} --agents triangular")
    assert check.check(published)[0]
    # Merging again changes nothing (the records are there as they are).
    before = sorted(p.read_bytes() for p in published.rglob("*.json"))
    assert main(argv) == 0
    assert "0 records merged" in capsys.readouterr().err
    assert sorted(p.read_bytes() for p in published.rglob("*.json")) == before


def test_merge_refuses_to_replace_a_different_record(
    runs: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    published, new = runs
    assert main(["bench", "--merge", str(new), "--out", str(published)]) == 0
    path = records.record_path(new, "sim", "triangular", "train-00")
    record = json.loads(path.read_text())
    record["final_iou"] = 0.5
    path.write_text(json.dumps(record))
    before = (published / "bench.json").read_text()
    assert main(["bench", "--merge", str(new), "--out", str(published)]) == 1
    err = capsys.readouterr().err
    assert "already there with other content" in err and "train-00.json" in err
    assert (published / "bench.json").read_text() == before  # nothing written
    assert all("note" not in r for r in records.iter_records(published))


def test_merge_refuses_records_off_the_suite(runs: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    published, new = runs
    path = records.record_path(new, "sim", "triangular", "train-00")
    record = json.loads(path.read_text())
    record["cloth"]["elastic"] = 41.0
    path.write_text(json.dumps(record))
    assert main(["bench", "--merge", str(new), "--out", str(published)]) == 1
    assert "does not match the frozen suite" in capsys.readouterr().err
    assert not records.record_path(published, "sim", "triangular", "cloth-00-0").exists()


def test_note_without_merge_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--out", str(tmp_path), "--note", "x"]) == 2
    assert "--note goes with --merge" in capsys.readouterr().err


def test_merge_into_a_new_directory_publishes_the_run_there(
    runs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, new = runs
    dest = tmp_path / "results" / "fresh"  # its parent does not exist either
    assert main(["bench", "--merge", str(new), "--out", str(dest)]) == 0
    assert "2 records merged" in capsys.readouterr().err
    assert sorted(p.relative_to(dest) for p in dest.rglob("*/*.json")) == sorted(
        p.relative_to(new) for p in new.rglob("*/*.json")
    )
    theirs, ours = (json.loads((d / "bench.json").read_text()) for d in (new, dest))
    assert {k: ours[k] for k in ("preset", "env_version", "suite_version")} == {
        k: theirs[k] for k in ("preset", "env_version", "suite_version")
    }
    assert [a["label"] for a in ours["agents"]] == ["triangular"]
    assert ours["commands"] == [c.replace(f"--out {new}", f"--out {dest}") for c in theirs["commands"]]
    assert check.check(dest)[0]
    assert main(["leaderboard", str(dest), "--out", str(tmp_path / "board.md")]) == 0


def test_merge_will_not_take_over_a_folder_that_is_not_a_results_directory(
    runs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, new = runs
    other = tmp_path / "notes"
    other.mkdir()
    (other / "todo.txt").write_text("not a results directory")
    assert main(["bench", "--merge", str(new), "--out", str(other)]) == 1
    assert "bench.json: missing" in capsys.readouterr().err
    assert sorted(p.name for p in other.iterdir()) == ["todo.txt"]
