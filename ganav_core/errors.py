"""The one exception type the CLI turns into a single line for the user."""


class GanavError(Exception):
    """A user-facing problem: bad input, bad file, bad parameter. The message says what and where."""


class ConfigError(GanavError, ValueError):
    """A configuration value or key that is not allowed; the message names the key and the allowed values."""
