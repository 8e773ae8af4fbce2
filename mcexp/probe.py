"""`python -m mcexp.probe`:
the short name of `python -m mcexp.analysis.probe` (same arguments)."""

from mcexp.analysis.probe import main

__all__ = ["main"]

if __name__ == "__main__":
    main()
