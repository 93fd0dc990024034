"""The one error type for bad input, and its one message format.

Every rule broken by a vehicle file, a scenario, a campaign, a command-line
option or an argument of the Python API raises :class:`InputError`, whose
message is one line: ``FILE: FIELD = VALUE: RULE``. For an argument of a
Python call, FILE is the function's name.
"""

__all__ = ["InputError", "MISSING"]

MISSING = object()
"""The value of a required field that is absent (shown as ``<missing>``)."""


class InputError(ValueError):
    """Bad input: ``source: field = value: rule``.

    Attributes
    ----------
    source, field, value, rule
        The parts of the message.
    """

    def __init__(self, source, field, value, rule):
        self.source, self.field, self.value, self.rule = source, field, value, rule
        super().__init__(f"{source}: {field} = {_show(value)}: {rule}")


def _show(value):
    if value is MISSING:
        return "<missing>"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
