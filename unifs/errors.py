"""The exceptions every command maps to an exit status (unifs.cli.run_main): bad input exits 2, a
failed run 1. Imports nothing of unifs, so that the spec system and the command line both can."""


class SpecError(ValueError):
    """A spec that cannot be composed or validated; the message names the file, key or value.

    `key` (dotted) names the offending field when validation knows it, so the loader can say which
    file or override set it.
    """

    def __init__(self, message: str, key: str = ""):
        super().__init__(message)
        self.key = key


class RunFailed(RuntimeError):
    """A run that could not finish (e.g. a NaN loss): message printed, exit status 1."""
