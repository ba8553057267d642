"""The errors liescrew raises for bad input."""


class URDFError(ValueError):
    """Something inside a URDF file is wrong; the message names the file and the link or joint."""
