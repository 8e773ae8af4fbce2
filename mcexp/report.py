"""`python -m mcexp.report`:
the short name of `python -m mcexp.analysis.report` (same arguments)."""

from mcexp.analysis.report import main

__all__ = ["main"]

if __name__ == "__main__":
    main()
