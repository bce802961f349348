"""Errors that the command line turns into a one-line message and exit code 2."""


class InputError(Exception):
    """Bad user input (a file, a field, an option). ``str(err)`` is one line naming what and where."""

    def __init__(self, message: str, *, path=None, field=None, row=None):
        self.path = None if path is None else str(path)
        self.field = field
        self.row = row
        self.message = message
        parts = []
        if self.path is not None:
            parts.append(self.path)
        if field is not None:
            parts.append(f"field '{field}'")
        if row is not None:
            parts.append(f"row {row}")
        prefix = ": ".join([", ".join(parts)]) if parts else ""
        text = f"{prefix}: {message}" if prefix else message
        super().__init__(" ".join(text.split()))


def with_path(err: InputError, path) -> InputError:
    """The same error naming ``path`` when it names no file yet (e.g. a section checked on its own)."""
    if err.path is not None:
        return err
    return InputError(err.message, path=path, field=err.field, row=err.row)
