"""The exceptions of rotorvib.

Every error of the library reaches Python as one of these classes, with the library's message
(lower-case, naming the thing that is wrong and where) and attributes that say where:

- ``ScenarioError`` (a ``ValueError``): a scenario that does not parse or validate, or a data
  file it names that cannot be read. ``file``, ``line`` and ``col`` (1-based) of the first
  problem, and ``problems``: every problem as ``(file, line, col, message)`` (``line`` and
  ``col`` are None where the problem has no place in the file, e.g. a matrix file's own line
  is then in the message).
- ``StateSpaceError`` (a ``ValueError``): matrices of the wrong shape (``matrix`` names it),
  a NaN or infinite entry (``matrix``, ``row``, ``col``, 1-based), bad channel lists,
  systems that cannot be connected.
- ``FrequencyError`` (a ``ValueError``): a frequency on a pole of the plant, not finite, or a
  loop that is ill-posed there (``omega_rad_s``).
- ``DeviceError`` (a ``ValueError``): an unknown preset or parameter, a missing one, a value
  outside its physical range.
- ``ObjectiveError`` (a ``ValueError``): weights, lengths or a nominal response that cannot
  form J.
- ``RunError`` (a ``RuntimeError``): an analysis that could not complete (its message names
  the scenario and the analysis).
- ``ResultFolderError`` (an ``OSError``): the result folder is refused (not a rotorvib result
  folder, an input inside it, a file the program did not write) or cannot be written.
- ``VersionMismatchError`` (a ``RuntimeError``): a Dask worker runs another rotorvib build
  than the client.

All derive from ``RotorvibError``. Ctrl-C during a run raises the built-in
``KeyboardInterrupt`` after the result writer has removed its temporary folder.
"""

from __future__ import annotations


class RotorvibError(Exception):
    """Base class of every rotorvib error."""


class ScenarioError(RotorvibError, ValueError):
    """A scenario that does not parse or validate (``file``, ``line``, ``col``, ``problems``)."""

    file: str | None = None
    line: int | None = None
    col: int | None = None
    problems: list = []


class StateSpaceError(RotorvibError, ValueError):
    """Matrices or channels that do not form a plant (``matrix``, ``row``, ``col`` when known)."""

    matrix: str | None = None
    row: int | None = None
    col: int | None = None


class FrequencyError(RotorvibError, ValueError):
    """A frequency where the response does not exist (``omega_rad_s``, rad/s)."""

    omega_rad_s: float | None = None


class DeviceError(RotorvibError, ValueError):
    """A device preset that cannot be built or evaluated."""


class ObjectiveError(RotorvibError, ValueError):
    """A performance index that cannot be formed or evaluated."""


class RunError(RotorvibError, RuntimeError):
    """An analysis that could not complete."""


class ResultFolderError(RotorvibError, OSError):
    """A result folder that is refused or cannot be written."""


class VersionMismatchError(RotorvibError, RuntimeError):
    """A Dask worker whose rotorvib build differs from the client's."""


__all__ = [
    "RotorvibError",
    "ScenarioError",
    "StateSpaceError",
    "FrequencyError",
    "DeviceError",
    "ObjectiveError",
    "RunError",
    "ResultFolderError",
    "VersionMismatchError",
]
