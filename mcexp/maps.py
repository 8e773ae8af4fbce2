"""`python -m mcexp.maps`:
the short name of `python -m mcexp.analysis.maps` (same arguments)."""

from mcexp.analysis.maps import main

__all__ = ["main"]

if __name__ == "__main__":
    main()
