"""Errors the command line turns into one clear line and a non-zero exit."""


class LexibenchError(Exception):
    """A usage, configuration or input error: printed as one line, exit status 2."""

    exit_code = 2


class SuiteError(LexibenchError):
    """A malformed suite file; the message names the file, the key and what is wrong."""


class RunStoreError(LexibenchError):
    """A run directory that cannot be used as asked (mixed configuration, corrupt records)."""
