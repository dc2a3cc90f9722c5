"""The README's fold tables come from the published records (bench/results): every "mean ± std"
cell of theirs is the records' number, rounded as printed."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from halffold.bench import records

ROOT = Path(__file__).resolve().parent.parent

#: README row name -> the agent label of its records on the sim track of bench/results/table1.
ROWS = {
    "Random": "random",
    "Triangular": "triangular",
    "DDPG-Critic": "ddpg-critic",
    "AdaFold-OL": "adafold-ol",
    "AdaFold-NL": "adafold-nl",
    "**AdaFold**": "adafold",
    "AdaFold-Oracle (the simulator as the model)": "oracle,candidates=30",
    "AdaFold-Oracle (the simulator as the model), N = 30": "oracle,candidates=30",
    "PPO, 49k env steps on the training cloth (`halffold rl train`)": "rl,checkpoint=runs/rl/ppo-49k",
    "best fixed shape, tuned on the training cloth": "tuned-shape",
}
_CELL = re.compile(r"\*{0,2}(\d\.\d\d) ± (\d\.\d\d)\*{0,2}")


def _tables(text: str) -> list[list[list[str]]]:
    """The README's tables whose header names the training cloth: rows of cells."""
    tables, current = [], None
    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if current is None:
                current = [cells]
            else:
                current.append(cells)
        else:
            if (
                current
                and "training cloth" in current[0]
                and {"10 unseen cloths", "10 random cloths"} & set(current[0])
            ):
                tables.append(current)
            current = None
    return tables


def test_the_readme_fold_tables_are_the_records() -> None:
    by_label: dict[str, dict[str, list[float]]] = {}
    for r in records.iter_records(ROOT / "bench" / "results" / "table1"):
        if r["track"] == "sim":
            by_label.setdefault(r["agent"], {}).setdefault(r["group"], []).append(r["final_iou"])
    tables = _tables((ROOT / "README.md").read_text())
    assert len(tables) == 2, [t[0] for t in tables]
    checked = 0
    for table in tables:
        header = table[0]
        columns = {"training": header.index("training cloth")}
        columns["random"] = next(i for i, h in enumerate(header) if h in ("10 unseen cloths", "10 random cloths"))
        for row in table[2:]:
            label = ROWS[row[0]]
            for group, col in columns.items():
                m = _CELL.fullmatch(row[col])
                assert m, row
                v = np.asarray(by_label[label][group])
                assert len(v) == 20
                assert (m.group(1), m.group(2)) == (f"{v.mean():.2f}", f"{v.std(ddof=1):.2f}"), (row[0], group)
                checked += 1
    assert checked == 2 * (6 + 9)
