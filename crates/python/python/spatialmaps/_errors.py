"""The exceptions of :mod:`spatialmaps`.

Every error raised by the library carries the one-line message that the ``spatialmaps``
command prints after ``spatialmaps: error:``.
"""


class SpatialMapsError(Exception):
    """Base class of every error raised by :mod:`spatialmaps`."""


class InputError(SpatialMapsError, ValueError):
    """Input that cannot be used: arrays of the wrong shape, out-of-range indices, a file whose
    content does not follow its format, ground truth inconsistent with the meshes, a mesh
    refused for its problems (degenerate or duplicate faces, unreferenced vertices), unknown
    options."""


class FileError(SpatialMapsError, OSError):
    """The operating system refused to open, read or write a file."""


class ComputationError(SpatialMapsError, RuntimeError):
    """An algorithm failed on valid input (for example an eigensolver that did not converge)."""
