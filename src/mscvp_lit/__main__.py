"""``python -m mscvp_lit``: the Hydra app (see :mod:`mscvp_lit.cli`)."""

from mscvp_lit.cli import main

if __name__ == "__main__":
    main()
