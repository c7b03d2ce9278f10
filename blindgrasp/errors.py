"""The face's error: a scenario file, or a command-line override of it, is wrong; and the
"did you mean" of its messages."""
import difflib


class ScenarioError(ValueError):
    """A scenario file is wrong; the message names the file, the key or path, and what was expected."""


class ScenarioWarning(UserWarning):
    """A scenario value is accepted but doubtful (e.g. mu > 10); the message names the file and key.
    The CLI prints it as one `warning: ...` line on stderr."""


def suggest(word, choices) -> str:
    """' (did you mean "x"?)' for the closest of choices, or ''."""
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
