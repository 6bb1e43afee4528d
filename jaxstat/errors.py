"""The one exception type for bad input, raised before any tracing happens."""


class InputError(ValueError):
    """Bad input: names the field, the value and what is allowed.

    The CLI turns it into one line on stderr and exit status 2.
    """
