"""The errors and warnings liescrew raises."""


class URDFError(ValueError):
    """Something inside a URDF file is wrong; the message names the file and the link or joint."""


class URDFWarning(UserWarning):
    """A URDF loads, but something in it is physically impossible (the values are used as written), or is an
    incomplete form read as Pinocchio reads it (an undeclared namespace prefix, an ``<inertial>`` without
    ``<inertia>`` or ``<mass>``, placeholder limits ``[0, 0]``: see docs/urdf.md).

    ``Robot.from_urdf(path, strict=True)`` raises :class:`URDFError` instead."""


class BackendError(ValueError):
    """A backend asked for by name (``backend="numba"``, ``LIESCREW_BACKEND=numba``) cannot run here: numba is
    missing, fails to import, or fails to compile a kernel. The message says why."""


class BackendWarning(RuntimeWarning):
    """The default backend (numba) cannot run here, so the robot runs on ``"compiled"`` (the same generated
    code, without numba): the numbers are the same, single calls slower. Said once, with the reason."""


class CacheWarning(UserWarning):
    """The code cache (``$LIESCREW_CACHE_DIR``) cannot be used, or held a damaged file: the numbers are computed
    anyway (in memory, or from the rebuilt file). Said once per folder or file."""
