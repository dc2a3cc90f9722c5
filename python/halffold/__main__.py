"""``python -m halffold``: the command line (see :mod:`halffold.cli`)."""

from halffold.cli import main

raise SystemExit(main())
