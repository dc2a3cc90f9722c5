"""The HalfFold benchmark: the frozen evaluation suite and the ``halffold bench`` runner.

- :mod:`halffold.bench.suite`: the folds of each track (``sim``, ``camera``, the perception
  tracks, ``generalization``), published as data versioned with ``ENV_VERSION``;
- :mod:`halffold.bench.paper`: the paper's numbers (Table I, its ordering, the perception table);
- :mod:`halffold.bench.runner`: agents x folds, one JSON record per fold (:mod:`~halffold.bench.records`),
  resumable, ``--jobs`` / ``--ray`` through :mod:`halffold.parallel`; agents looked up by name in
  :mod:`halffold.agents.registry`;
- :mod:`halffold.bench.summary`: ``summary.md`` / ``summary.csv`` (statistics of
  :mod:`halffold.stats`, the perception table of :mod:`~halffold.bench.perception`), with the
  figures of :mod:`~halffold.bench.plots` and the GIFs of :mod:`~halffold.bench.gifs`;
- :mod:`halffold.bench.check`: does a results directory match the frozen suite;
- :mod:`halffold.bench.leaderboard`: ``LEADERBOARD.md`` from checked results directories.

From Python::

    from halffold.bench import runner, summary

    agents = [runner.parse_agent("triangular"), runner.parse_agent("oracle,candidates=10")]
    runner.run("out/bench", runner.tasks(agents, ["sim"], ["train-00", "cloth-00-0"]))
    summary.write_summary("out/bench")
"""
