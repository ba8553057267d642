"""The errors liescrew raises for bad input."""


class URDFError(ValueError):
    """Something inside a URDF file is wrong; the message names the file and the link or joint."""


class URDFWarning(UserWarning):
    """A URDF loads, but something in it is physically impossible (the values are used as written).

    ``Robot.from_urdf(path, strict=True)`` raises :class:`URDFError` instead."""
