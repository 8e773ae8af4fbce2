"""`python -m mcexp.compare A B`:
the short name of `python -m mcexp.analysis.compare` (same arguments)."""

from mcexp.analysis.compare import main

__all__ = ["main"]

if __name__ == "__main__":
    main()
