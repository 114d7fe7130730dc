"""The one exception type for bad experiment specs."""


class SpecError(ValueError):
    """A spec that cannot be composed or validated; the message names the file, key or value.

    `key` (dotted) names the offending field when validation knows it, so the loader can say which
    file or override set it.
    """

    def __init__(self, message: str, key: str = ""):
        super().__init__(message)
        self.key = key
