"""The one exception every bag tool raises for a path it cannot use."""

from __future__ import annotations

from pathlib import Path


class BagError(Exception):
    """A path is not a usable bag: missing, not MCAP, damaged, or would be overwritten.

    Parameters
    ----------
    path : str or Path
        The file or directory the problem is about.
    problem : str
        What is wrong with it, in words a user can act on.

    Attributes
    ----------
    path : Path
        The offending path.
    problem : str
        The bare description, without the path.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")
