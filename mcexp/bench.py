"""`python -m mcexp.bench`:
the short name of `python -m mcexp.experiment.bench` (same arguments)."""

from mcexp.experiment.bench import main

__all__ = ["main"]

if __name__ == "__main__":
    main()
