"""`python -m mcexp.replay`:
the short name of `python -m mcexp.experiment.replay` (same arguments)."""

from mcexp.experiment.replay import main

__all__ = ["main"]

if __name__ == "__main__":
    main()
