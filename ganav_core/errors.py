"""The one exception type the CLI turns into a single line for the user, and the line for a file-system error."""

import os


class GanavError(Exception):
    """A user-facing problem: bad input, bad file, bad parameter. The message says what and where."""


class ConfigError(GanavError, ValueError):
    """A configuration value or key that is not allowed; the message names the key and the allowed values."""


def os_error_line(exc: OSError) -> str:
    """One line for a file-system error the commands did not anticipate (a full disk, a folder that is a
    broken link, no permission): what went wrong and on which path, not a traceback."""
    paths = [os.fsdecode(f) for f in (exc.filename, exc.filename2) if isinstance(f, (str, bytes, os.PathLike))]
    what = exc.strerror or type(exc).__name__
    line = f"{what}: {' -> '.join(paths)}" if paths else f"{what} ({exc})"
    broken = [f for f in paths if os.path.islink(f) and not os.path.exists(f)]
    if broken:
        line += f" (a link to {os.readlink(broken[0])}, which does not exist)"
    return line
