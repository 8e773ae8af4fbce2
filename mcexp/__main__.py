"""``python -m mcexp``: the Hydra app (see :mod:`mcexp.experiment.app`)."""

from mcexp.experiment.app import main

if __name__ == "__main__":
    main()
