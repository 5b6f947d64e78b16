"""The base of every error that a user's input can cause (a file, a field, an object): entry points print
such errors as one line and exit non-zero; anything else is a bug and keeps its traceback."""


class UserError(ValueError):
    """Bad input: the message names the file, config field or object at fault."""
