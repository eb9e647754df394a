"""``python -m mscvp_lit``: the Hydra app (see :mod:`mscvp_lit.app`)."""

from mscvp_lit.app.main import main

if __name__ == "__main__":
    main()
