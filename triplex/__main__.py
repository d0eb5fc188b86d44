"""``python -m triplex``: the same command line as ``triplex`` (:mod:`triplex.apps.cli`)."""

from triplex.apps.cli import main

raise SystemExit(main())
