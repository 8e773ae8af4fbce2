"""``python -m mcexp``: the Hydra app (see :mod:`mcexp.app`)."""

from mcexp.app import main

if __name__ == "__main__":
    main()
