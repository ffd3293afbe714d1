"""The one exception type a user sees: its message says what is wrong and what to do."""


class DanceError(Exception):
    """A problem with the user's input (file, setting, weights), not a bug."""
