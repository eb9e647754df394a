"""Entry point of ``python -m mscvp_lit.bench``."""

from mscvp_lit.bench.cli import main

raise SystemExit(main())
