"""The one error type for bad input, and its one message format.

Every rule broken by a vehicle file, a scenario, a campaign, a command-line
option or an argument of the Python API raises :class:`InputError`, whose
message is one line: ``FILE: FIELD = VALUE: RULE``. For an argument of a
Python call, FILE is the function's name.
"""

import operator

__all__ = ["InputError", "MISSING", "bounded_integer"]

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


def bounded_integer(source, field, value, low, high=None):
    """``value`` as an int in ``low .. high``, else :class:`InputError`.

    Any integer type is accepted (``numpy.int64`` too); ``bool`` and
    non-integers are not.

    Parameters
    ----------
    source, field : str
        Names for the message: a file, ``command line`` or a function, and the
        field, option or argument.
    value : object
    low : int
    high : int, optional
        No upper bound if omitted.

    Returns
    -------
    int

    Examples
    --------
    >>> import numpy as np
    >>> bounded_integer("f", "n", np.int64(3), 1, 10)
    3
    """
    try:
        number = None if isinstance(value, bool) else operator.index(value)
    except TypeError:
        number = None
    if number is None:
        raise InputError(source, field, value, "must be an integer")
    if number < low or (high is not None and number > high):
        raise InputError(source, field, number, f"must be an integer in {low} .. {high}" if high is not None else
                         f"must be an integer >= {low}")
    return number
