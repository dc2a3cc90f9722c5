"""The leaderboard as a static site (``halffold leaderboard DIR... --html SITE``).

``SITE/index.html`` holds the same rows as ``LEADERBOARD.md``, read from the same records
(:func:`halffold.bench.leaderboard.collect`, so a directory off the frozen suite is refused here
too): the Table I tracks beside the paper's numbers, the other tracks by cloth group, each cell
with its 95% bootstrap interval, the success rate, the planning time per step, the commands that
produced the row and, where one exists, a GIF of one fold. The figures (Table I's bars, drawn
from the records when matplotlib is installed; the ablations and the horizon sweep where a
results directory or an asset folder has them) and the GIFs are copied next to it.

The page is one HTML file with its style and a few lines of plain JavaScript inline (a click on a
column header sorts the table); it loads nothing from the network and opens from disk.

GIFs are looked up as ``gifs/<agent>.gif`` (the name ``halffold bench --gif`` writes) in each
results directory, then in each asset folder (default: ``docs/img`` of the working directory,
where the repository keeps the published ones).
"""

from __future__ import annotations

import html
import json
import shlex
import shutil
from pathlib import Path
from typing import Any

from halffold import _core
from halffold.bench import paper, records, runner, suite
from halffold.bench.leaderboard import collect, commands_of, display_name, order_checks, paper_key, ranked
from halffold.bench.summary import GROUP_TITLES, rows
from halffold.stats import stats

__all__ = ["site_tables", "write_site"]

#: Where the repository keeps assets of the published results (GIFs under gifs/, figures).
DEFAULT_ASSETS = ("docs/img",)
#: The figures copied from a results directory or an asset folder, with their captions.
_FIGURES = {
    "ablations": "The paper's ablations of AdaFold (final IoU over all folds, 95% bootstrap interval).",
    "horizon": "Final IoU against the planner's horizon H.",
}
REPOSITORY = "https://github.com/halffold/halffold"


def _ran(command: str, label: str, track: str) -> bool:
    """Whether ``halffold bench`` ``command`` ran agent ``label`` on ``track``."""
    words = shlex.split(command)
    opts: dict[str, list[str]] = {}
    key = ""
    for w in words[2:]:
        if w.startswith("--"):
            key = w
            opts.setdefault(key, [])
        elif key:
            opts[key].append(w)
    preset = runner.PRESETS.get((opts.get("--preset") or ["quick"])[0], {})
    agents = opts.get("--agents") or list(preset.get("agents", []))
    agents += [e.partition("=")[0] for e in opts.get("--agent-entry", [])]
    tracks = opts.get("--track") or list(preset.get("tracks", []))
    return label in agents and track in tracks


def _stat_cell(values: list[float], ref: tuple[float, float] | None = None) -> dict[str, Any] | None:
    if not values:
        return None
    s = stats(values)
    if ref:
        s["paper_mean"], s["paper_std"] = ref
    return s


def _collect(dirs: list[str | Path]) -> list[tuple[Path, list[dict[str, Any]], dict[str, Any]]]:
    """(directory, its records, its manifest) per directory, each checked against the suite."""
    out = []
    for d in dirs:
        recs, (manifest,) = collect([d])
        out.append((Path(d), recs, manifest))
    return out


def site_tables(dirs: list[str | Path]) -> list[dict[str, Any]]:
    """One table per track with ranked agents, in LEADERBOARD.md's order: ``track``, ``kind``
    (``table1`` or ``groups``), ``groups`` [(group, title)], ``rows`` (rank, name, label, cells
    per group, ``all``, success, planning s/step, commands, the records' results directory) and,
    for the Table I tracks, the paper's ordering ``checks``."""
    return _tables(_collect(dirs))


def _tables(collected: list[tuple[Path, list[dict[str, Any]], dict[str, Any]]]) -> list[dict[str, Any]]:
    # One directory at a time, so that every row knows the runs it came from.
    commands: dict[tuple[str, str], list[str]] = {}
    sources: dict[tuple[str, str], list[str]] = {}
    for d, recs, manifest in collected:
        for r in recs:
            key = (r["track"], r["agent"])
            if str(d) not in sources.setdefault(key, []):
                sources[key].append(str(d))
                ran = [c for c in commands_of(manifest) if _ran(c, r["agent"], r["track"])]
                commands.setdefault(key, []).extend(ran or [f"(records in {d})"])
    every = [r for _, recs, _ in collected for r in recs]
    tables = []
    for track in [*suite.TABLE1_TRACKS, *(t for t in suite.TRACKS if t not in suite.TABLE1_TRACKS)]:
        folds = suite.folds(track)
        complete = ranked(every, track)  # LEADERBOARD.md's rows, in its order
        if not complete:
            continue
        kind = "table1" if track in suite.TABLE1_TRACKS else "groups"
        groups = [g for g in suite.GROUPS if any(f["group"] == g for f in folds)]
        counts = {g: sum(f["group"] == g for f in folds) for g in groups}
        table_rows = []
        for rank, (label, rs) in enumerate(complete, 1):
            name, row_paper = display_name(rs[0]), paper_key(rs[0])
            ref = paper.TABLE1.get(row_paper or "", {}) if kind == "table1" else {}
            table_rows.append(
                {
                    "rank": rank,
                    "name": name,
                    "paper_key": row_paper,
                    "label": label,
                    "groups": {
                        g: _stat_cell([r["final_iou"] for r in rs if r["group"] == g], ref.get(g)) for g in groups
                    },
                    "all": _stat_cell([r["final_iou"] for r in rs]),
                    "success": sum(bool(r["success"]) for r in rs) / len(rs),
                    "planning_s_per_step": sum(r["planning_s_per_step"] for r in rs) / len(rs),
                    "steps": sum(r["steps"] for r in rs) / len(rs),
                    "commands": commands.get((track, label), []),
                    "sources": sources.get((track, label), []),
                }
            )
        table: dict[str, Any] = {
            "track": track,
            "kind": kind,
            "folds": len(folds),
            "groups": [(g, f"{GROUP_TITLES.get(g, g)}, {counts[g]} folds") for g in groups],
            "rows": table_rows,
        }
        if kind == "table1":
            table["checks"] = _order_checks(table_rows)
        tables.append(table)
    return tables


def _order_checks(table_rows: list[dict[str, Any]]) -> list[tuple[bool, str]]:
    """The paper's claims on these rows (:func:`~halffold.bench.leaderboard.order_checks`, on
    the best-ranked row of each paper name), as LEADERBOARD.md checks them."""
    by_name: dict[str, dict[str, Any]] = {}
    for row in table_rows:
        if row["paper_key"] is not None:
            by_name.setdefault(row["paper_key"], row["all"])
    return order_checks(by_name)


# --- assets -----------------------------------------------------------------------------------


def _find(name: str, folders: list[Path]) -> Path | None:
    for folder in folders:
        path = folder / name
        if path.is_file():
            return path
    return None


def _copy_gifs(tables: list[dict[str, Any]], dirs: list[Path], assets: list[Path], site: Path) -> dict[str, str]:
    """Agent label -> the GIF's path relative to ``site``, for the labels that have one."""
    found = {}
    folders = [d / "gifs" for d in dirs] + [a / "gifs" for a in assets]
    for label in dict.fromkeys(row["label"] for t in tables for row in t["rows"]):
        name = f"{records.slug(label)}.gif"
        src = _find(name, folders)
        if src is not None:
            (site / "gifs").mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, site / "gifs" / name)
            found[label] = f"gifs/{name}"
    return found


def _figures(dirs: list[Path], assets: list[Path], site: Path) -> list[tuple[str, str]]:
    """(relative path, caption) of the figures written or copied into ``site/figures``."""
    figures = site / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    out = []
    try:
        import matplotlib  # noqa: F401  (the bench extra)

        from halffold.bench import plots
    except ImportError:
        plots = None  # type: ignore[assignment]
    for k, d in enumerate(dirs):
        name = f"table1-{k}-{records.slug(d.name)}.png"
        manifest = d / "bench.json"
        order = [a["label"] for a in json.loads(manifest.read_text()).get("agents", [])] if manifest.is_file() else []
        if plots is not None:
            plots.table1(rows(d, order), figures / name, GROUP_TITLES)
        elif (d / "table1.png").is_file():
            shutil.copyfile(d / "table1.png", figures / name)
        else:
            continue
        out.append(
            (
                f"figures/{name}",
                f"Final IoU per cloth group of every agent in {d} (95% bootstrap intervals; diamonds: the paper's means, "
                "where it has them).",
            )
        )
    for stem, caption in _FIGURES.items():
        src = _find(f"{stem}.png", [*dirs, *assets])
        if src is not None:
            shutil.copyfile(src, figures / f"{stem}.png")
            out.append((f"figures/{stem}.png", caption))
    return out


# --- HTML -------------------------------------------------------------------------------------

_e = html.escape


def _num(value: float | None, fmt: str) -> str:
    return "" if value is None else format(value, fmt)


def _bar(s: dict[str, Any]) -> str:
    """A small axis from 0 to 1: the interval as a band, the mean as a tick, the paper's mean as a diamond."""
    lo, hi = 100 * s["ci_low"], 100 * s["ci_high"]
    parts = [
        f'<span class="band" style="left:{lo:.1f}%;width:{max(hi - lo, 0.6):.1f}%"></span>',
        f'<span class="mean" style="left:{100 * s["mean"]:.1f}%"></span>',
    ]
    if s.get("paper_mean") is not None:
        parts.append(f'<span class="paper" style="left:{100 * s["paper_mean"]:.1f}%" title="paper"></span>')
    return '<span class="bar" aria-hidden="true">' + "".join(parts) + "</span>"


def _iou_td(s: dict[str, Any] | None) -> str:
    if s is None:
        return '<td class="num" data-v="">—</td>'
    return (
        f'<td class="num iou" data-v="{s["mean"]:.6f}"><span class="m">{s["mean"]:.3f}</span> '
        f'<span class="sd">± {s["std"]:.3f}</span><br><span class="ci">[{s["ci_low"]:.3f}, {s["ci_high"]:.3f}]</span>'
        f"{_bar(s)}</td>"
    )


def _paper_td(s: dict[str, Any] | None) -> str:
    if s is None or s.get("paper_mean") is None:
        return '<td class="num paper-cell" data-v=""></td>'
    return (
        f'<td class="num paper-cell" data-v="{s["paper_mean"]:.6f}">{s["paper_mean"]:.2f} ± {s["paper_std"]:.2f}</td>'
    )


def _breakable(label: str) -> str:
    """``label`` escaped, with line-break opportunities after its commas and slashes."""
    return _e(label).replace(",", ",<wbr>").replace("/", "/<wbr>")


def _th(text: str, sort: str, first: str = "", cls: str = "") -> str:
    attrs = f' data-sort="{sort}"' if sort else ""
    attrs += f' data-first="{first}"' if first else ""
    attrs += f' class="{cls}"' if cls else ""
    return f'<th scope="col"{attrs}>{_e(text)}</th>'


def _table_html(table: dict[str, Any], gifs: dict[str, str]) -> str:
    table1 = table["kind"] == "table1"
    head = [_th("#", "num", "ascending"), _th("agent", "text"), _th("spec", "text"), _th("fold", "")]
    for _, title in table["groups"]:
        head.append(_th(title, "num"))
        if table1:
            head.append(_th("paper", "num", cls="paper-cell"))
    head += [
        _th(f"all {table['folds']} folds", "num"),
        _th("success", "num"),
        _th("planning s/step", "num", "ascending"),
        _th("commands", ""),
    ]
    body = []
    for row in table["rows"]:
        gif = gifs.get(row["label"])
        gif_td = (
            f'<td class="gif"><a href="{_e(gif)}"><img src="{_e(gif)}" alt="{_e(row["label"])}: one fold" '
            f'width="120" height="63"></a></td>'
            if gif
            else '<td class="gif none">—</td>'
        )
        cells = [
            f'<td class="num" data-v="{row["rank"]}">{row["rank"]}</td>',
            f'<td class="name" data-v="{_e(row["name"])}">{_e(row["name"])}</td>',
            f'<td class="spec" data-v="{_e(row["label"])}"><code>{_breakable(row["label"])}</code></td>',
            gif_td,
        ]
        for g, _ in table["groups"]:
            cells.append(_iou_td(row["groups"][g]))
            if table1:
                cells.append(_paper_td(row["groups"][g]))
        plan = row["planning_s_per_step"]
        cells += [
            _iou_td(row["all"]),
            f'<td class="num" data-v="{row["success"]:.6f}">{row["success"]:.0%}</td>',
            f'<td class="num" data-v="{plan:.9g}">{plan:.3g}</td>',
            '<td class="cmd"><details><summary>'
            + f"{len(row['commands'])} run{'s' if len(row['commands']) != 1 else ''}</summary>"
            + "".join(f"<pre><code>{_e(c)}</code></pre>" for c in row["commands"])
            + "<p>records: "
            + ", ".join(f"<code>{_e(s)}</code>" for s in row["sources"])
            + "</p></details></td>",
        ]
        body.append(f'<tr data-agent="{_e(row["label"])}">' + "".join(cells) + "</tr>")
    return (
        f'<div class="scroll"><table class="sortable" id="table-{_e(table["track"])}" data-track="{_e(table["track"])}">'
        f"<thead><tr>{''.join(head)}</tr></thead><tbody>{''.join(body)}</tbody></table></div>"
    )


_CSS = """
:root { --fg: #1d2430; --muted: #5b6575; --bg: #ffffff; --panel: #f4f6f9; --line: #d9dee6;
  --accent: #e8772e; --blue: #3a78c2; --ok: #2e8b57; --bad: #c0392b; }
@media (prefers-color-scheme: dark) {
  :root { --fg: #e4e8ee; --muted: #9aa4b2; --bg: #14181f; --panel: #1c222b; --line: #2d3541; }
}
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--fg);
  background: var(--bg); }
header { padding: 28px 32px 18px; border-bottom: 3px solid var(--accent); background: var(--panel); }
header h1 { margin: 0 0 6px; font-size: 26px; }
header p { margin: 4px 0; color: var(--muted); max-width: 1100px; }
nav { position: sticky; top: 0; z-index: 2; padding: 8px 32px; background: var(--bg); border-bottom: 1px solid var(--line); }
nav a { margin-right: 18px; color: var(--blue); text-decoration: none; font-weight: 600; }
main { padding: 8px 32px 40px; }
section { margin: 28px 0; }
h2 { font-size: 20px; margin: 0 0 8px; }
.scroll { overflow-x: auto; border: 1px solid var(--line); border-radius: 6px; }
table { border-collapse: collapse; width: 100%; font-size: 13px; }
th, td { padding: 5px 7px; border-bottom: 1px solid var(--line); text-align: left; vertical-align: middle; }
thead th { position: sticky; top: 0; background: var(--panel); white-space: nowrap; font-weight: 600; }
th[data-sort] { cursor: pointer; user-select: none; }
th[data-sort]:hover, th[data-sort]:focus { color: var(--blue); outline: none; }
th[data-sort]::after { content: " ↕"; color: var(--muted); font-weight: 400; }
th[aria-sort="ascending"]::after { content: " ▲"; color: var(--accent); }
th[aria-sort="descending"]::after { content: " ▼"; color: var(--accent); }
tbody tr:hover { background: var(--panel); }
td.num { font-variant-numeric: tabular-nums; white-space: nowrap; }
td.iou .m { font-weight: 700; }
td.iou .sd, td.iou .ci { color: var(--muted); font-size: 12px; }
.paper-cell { color: var(--muted); font-style: italic; }
.bar { position: relative; display: block; height: 7px; width: 96px; margin-top: 3px; background: var(--line);
  border-radius: 3px; }
.bar .band { position: absolute; top: 0; height: 7px; background: var(--blue); border-radius: 3px; }
.bar .mean { position: absolute; top: -2px; width: 2px; height: 11px; margin-left: -1px; background: var(--fg); }
.bar .paper { position: absolute; top: -1px; width: 8px; height: 8px; margin-left: -4px; background: var(--accent);
  transform: rotate(45deg); }
td.spec { min-width: 150px; }
td.name { min-width: 110px; }
td.gif img { display: block; border-radius: 4px; border: 1px solid var(--line); }
td.gif.none { color: var(--muted); }
td.cmd summary { cursor: pointer; color: var(--blue); white-space: nowrap; }
pre { margin: 6px 0; padding: 8px 10px; background: var(--panel); border-radius: 4px; overflow-x: auto; font-size: 12px; }
code { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace; }
ul.checks { list-style: none; padding-left: 0; }
ul.checks li::before { content: "✔ "; color: var(--ok); font-weight: 700; }
ul.checks li.bad::before { content: "✘ "; color: var(--bad); }
.legend { color: var(--muted); font-size: 13px; }
.legend .sw { display: inline-block; width: 14px; height: 7px; vertical-align: middle; background: var(--blue); }
.legend .dm { display: inline-block; width: 8px; height: 8px; vertical-align: middle; background: var(--accent);
  transform: rotate(45deg); margin: 0 2px; }
figure { margin: 16px 0; }
figure img { max-width: 100%; border: 1px solid var(--line); border-radius: 6px; background: #fff; }
figcaption { color: var(--muted); font-size: 13px; }
footer { padding: 16px 32px; color: var(--muted); font-size: 12px; border-top: 1px solid var(--line); }
"""

_JS = """
(function () {
  "use strict";
  function key(td) {
    var v = td ? td.getAttribute("data-v") : null;
    return v === null ? "" : v;
  }
  function sortTable(table, index, th) {
    var type = th.getAttribute("data-sort");
    var now = th.getAttribute("aria-sort");
    var dir = now === "descending" ? "ascending" : now === "ascending" ? "descending"
      : (th.getAttribute("data-first") || (type === "num" ? "descending" : "ascending"));
    var sign = dir === "ascending" ? 1 : -1;
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    rows.forEach(function (row, i) { row.dataset.pos = i; });
    rows.sort(function (a, b) {
      var x = key(a.cells[index]), y = key(b.cells[index]);
      if (x === "" || y === "") { return (x === "") - (y === "") || a.dataset.pos - b.dataset.pos; }
      var c = type === "num" ? parseFloat(x) - parseFloat(y) : (x < y ? -1 : x > y ? 1 : 0);
      return sign * c || a.dataset.pos - b.dataset.pos;
    });
    rows.forEach(function (row) { body.appendChild(row); });
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (h) { h.removeAttribute("aria-sort"); });
    th.setAttribute("aria-sort", dir);
  }
  Array.prototype.forEach.call(document.querySelectorAll("table.sortable"), function (table) {
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (th, index) {
      if (!th.hasAttribute("data-sort")) { return; }
      th.tabIndex = 0;
      th.title = "sort by " + th.textContent;
      th.addEventListener("click", function () { sortTable(table, index, th); });
      th.addEventListener("keydown", function (e) {
        if (e.key === "Enter" || e.key === " ") { e.preventDefault(); sortTable(table, index, th); }
      });
    });
    table.tHead.rows[0].cells[0].setAttribute("aria-sort", "ascending");
  });
})();
"""


def _track_title(table: dict[str, Any]) -> str:
    return f"Table I, track {table['track']}" if table["kind"] == "table1" else f"Track {table['track']}"


def _submit_html(dirs: list[str]) -> str:
    steps = [
        "halffold bench --preset table1 --agent-entry mine=mypkg.agents:make_agent --agents mine --out out/mine",
        "halffold bench --preset generalization --agent-entry mine=mypkg.agents:make_agent --agents mine --out out/mine",
        "halffold bench --check out/mine",
        "halffold bench --preset table1 --agent-entry mine=mypkg.agents:make_agent --agents mine --out out/mine "
        "--folds train-00 --gif",
        "halffold leaderboard " + " ".join(dirs) + " out/mine --html out/site",
    ]
    return f"""
<p>An agent is a Python object with <code>reset(obs, info)</code> and <code>act(obs, info)</code>
(<code>halffold.agents.Agent</code>), made by a factory <code>make_agent(env, seed, **config)</code>.
An installed package can declare the factory as an entry point (<code>[project.entry-points."halffold.agents"]</code>)
and be named by that entry's name instead of <code>--agent-entry</code>.</p>
<ol>
<li>Run it on every fold of the Table I tracks (and of the generalization track if it can fold other shapes):
<pre><code>{_e(steps[0])}
{_e(steps[1])}</code></pre></li>
<li>Check that every record matches the frozen suite (the same folds, seeds and metric; a mismatch is refused here too):
<pre><code>{_e(steps[2])}</code></pre></li>
<li>Optionally, a GIF of one fold (it lands in <code>out/mine/gifs/</code>, where this page finds it):
<pre><code>{_e(steps[3])}</code></pre></li>
<li>Rebuild the leaderboard and this page with your results beside the published ones, and look at your rows:
<pre><code>{_e(steps[4])}</code></pre></li>
<li>Open a pull request at <a href="{REPOSITORY}">{REPOSITORY}</a> that adds your results directory
(the <code>records/</code> and <code>bench.json</code>) under <code>bench/results/</code>, the regenerated
<code>LEADERBOARD.md</code>, and a line on where the agent's code and weights can be found. Only an agent
that ran every fold of a track is ranked on it.</li>
</ol>"""


def _page(tables: list[dict[str, Any]], dirs: list[str], manifests: list[dict[str, Any]], machines: list[str],
          gifs: dict[str, str], figures: list[tuple[str, str]]) -> str:  # fmt: skip
    sections = []
    for table in tables:
        tid = f"track-{table['track']}"
        checks = ""
        if table.get("checks"):
            items = "".join(f'<li class="{"ok" if ok else "bad"}">{_e(text)}</li>' for ok, text in table["checks"])
            checks = f'<h3>The paper\'s ordering (all {table["folds"]} folds)</h3><ul class="checks">{items}</ul>'
        sections.append(
            f'<section id="{_e(tid)}"><h2>{_e(_track_title(table))}</h2>'
            f'<p class="legend">{len(table["rows"])} ranked agents on {table["folds"]} folds. Each cell: mean ± sample '
            "std, [95% bootstrap interval of the mean]; the bar runs from 0 to 1 with the "
            '<span class="sw"></span> interval and, where the paper has a number, its mean <span class="dm"></span>. '
            "Click a column header to sort.</p>"
            f"{_table_html(table, gifs)}{checks}</section>"
        )
    figs = "".join(
        f'<figure><img src="{_e(src)}" alt="{_e(caption)}"><figcaption>{_e(caption)}</figcaption></figure>'
        for src, caption in figures
    )
    runs = "".join(
        f"<h3><code>{_e(d)}</code></h3><pre><code>{_e(chr(10).join(commands_of(m)))}</code></pre>"
        for d, m in zip(dirs, manifests)
    )
    nav = "".join(f'<a href="#track-{_e(t["track"])}">{_e(_track_title(t))}</a>' for t in tables)
    nav += '<a href="#figures">Figures</a><a href="#runs">Runs</a><a href="#submit">How to submit</a>'
    command = "halffold leaderboard " + " ".join(dirs) + " --html DIR"
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>HalfFold leaderboard</title>
<link rel="icon" href="data:,">
<style>{_CSS}</style>
</head>
<body>
<header>
<h1>HalfFold leaderboard</h1>
<p>Every agent on the frozen suite of <code>{_e(_core.ENV_VERSION)}</code> (suite version {suite.SUITE_VERSION}):
the same folds, seeds and metric, the final IoU of the folded cloth. Ranked by the mean over all of a track's folds;
only agents that ran every fold of a track are ranked. A fold succeeds at a final IoU of {_core.SUCCESS_IOU:g} or more.</p>
<p>Generated by <code>{_e(command)}</code>, the same records as <code>LEADERBOARD.md</code>.
Measured on: {_e("; ".join(machines))}.</p>
</header>
<nav>{nav}</nav>
<main>
{"".join(sections)}
<section id="figures"><h2>Figures</h2>{figs or "<p>No figures (matplotlib is not installed).</p>"}</section>
<section id="runs"><h2>Runs</h2><p>The <code>halffold bench</code> commands behind the records, per results directory
(each row lists its own under "commands").</p>{runs}</section>
<section id="submit"><h2>How to submit</h2>{_submit_html(dirs)}</section>
</main>
<footer>HalfFold {_e(_core.ENV_VERSION)} · <a href="{REPOSITORY}">{REPOSITORY}</a></footer>
<script>{_JS}</script>
</body>
</html>
"""


def _machine(m: dict[str, Any]) -> str:
    """``cpu (N cores, arch), os, Python x.y.z`` of a record's machine."""
    known = {"cpu", "cores", "arch", "os", "python"}
    extra = ", ".join(f"{k} {v}" for k, v in sorted(m.items()) if k not in known)
    head = f"{m.get('cpu', '?')} ({m.get('cores', '?')} cores, {m.get('arch', '?')}), {m.get('os', '?')}, Python {m.get('python', '?')}"
    return head + (f", {extra}" if extra else "")


def write_site(dirs: list[str | Path], out: str | Path, *, assets: list[str | Path] | None = None) -> Path:
    """Writes ``out/index.html`` (with ``out/figures/`` and ``out/gifs/``) from the records of
    ``dirs``; ``assets``: folders searched for GIFs and figures after the results directories
    (default: :data:`DEFAULT_ASSETS` where they exist). Returns the page's path."""
    site = Path(out)
    site.mkdir(parents=True, exist_ok=True)
    collected = _collect(dirs)
    tables = _tables(collected)
    paths = [d for d, _, _ in collected]
    asset_dirs = [Path(a) for a in (DEFAULT_ASSETS if assets is None else assets) if Path(a).is_dir()]
    gifs = _copy_gifs(tables, paths, asset_dirs, site)
    figures = _figures(paths, asset_dirs, site)
    machines = sorted({_machine(r["machine"]) for _, recs, _ in collected for r in recs if "machine" in r})
    manifests = [m for _, _, m in collected]
    page = site / "index.html"
    page.write_text(_page(tables, [str(d) for d in dirs], manifests, machines, gifs, figures), encoding="utf-8")
    return page
