"""Exception types of trunkdyn.

Every error raised for bad input is an :class:`InputError`; the command line turns it
into one line on standard error and exit status 2.
"""

from __future__ import annotations

__all__ = ["TrunkdynError", "InputError", "SolverError", "ComputeError"]


class TrunkdynError(Exception):
    """Base class of every error the library raises on purpose."""


class InputError(TrunkdynError, ValueError):
    """Input that cannot be analysed: a malformed file, an out-of-range value, ...

    Parameters
    ----------
    problem : str
        What is wrong, in words a researcher understands.
    source : str, optional
        The file (or other origin) of the input.
    where : str, optional
        The line, frame or column within ``source``.
    """

    def __init__(self, problem: str, *, source: str | None = None, where: str | None = None):
        self.problem = problem
        self.source = None if source is None else str(source)
        self.where = where
        super().__init__(self.__str__())

    def __reduce__(self):
        # Keep problem, source and where when the error crosses a process boundary
        # (a Dask worker raising it for the client to re-raise).
        return (_rebuild_input_error, (type(self), self.problem, self.source, self.where))

    def __str__(self) -> str:
        prefix = ""
        if self.source:
            prefix = self.source
            if self.where:
                prefix += f", {self.where}"
            prefix += ": "
        elif self.where:
            prefix = f"{self.where}: "
        return prefix + self.problem


class SolverError(TrunkdynError, RuntimeError):
    """A numerical solve failed or did not converge."""


class ComputeError(TrunkdynError, RuntimeError):
    """The parallel machinery failed: a worker died, the cluster went away."""


def _rebuild_input_error(cls, problem, source, where):
    return cls(problem, source=source, where=where)
