"""The one error type for bad input, and its one message format.

Every rule broken by a vehicle file, a scenario, a campaign, a command-line
option or an argument of the Python API raises :class:`InputError`, whose
message is one line: ``FILE: FIELD = VALUE: RULE``. For an argument of a
Python call, FILE is the function's name.

The checkers here serve the Python front door: :func:`bounded_integer`,
:func:`real_number`, :func:`checked_number` and :func:`real_times` check one
argument each;
:func:`front_door` turns a call that does not fit a function's signature (an
unknown keyword, a missing or an extra argument) into an :class:`InputError`.
"""

import functools
import inspect
import math
import numbers
import operator

import numpy as np

__all__ = ["InputError", "MISSING", "bounded_integer", "real_number", "checked_number", "real_times", "front_door"]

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


_BOUNDS = {"gt": (">", operator.gt), "ge": (">=", operator.ge), "lt": ("<", operator.lt), "le": ("<=", operator.le)}


def real_number(source, field, value, **bounds):
    """``value`` as a finite float within ``bounds``, else :class:`InputError`.

    Any real number type is accepted (``numpy.float32``, ``numpy.int64`` too);
    ``bool``, complex numbers, strings and arrays are not.

    Parameters
    ----------
    source, field : str
        Names for the message, as for :func:`bounded_integer`.
    value : object
    **bounds : float
        Limits by rule name: ``gt``, ``ge``, ``lt``, ``le``.

    Returns
    -------
    float

    Examples
    --------
    >>> real_number("f", "rho", np.float32(0.5), gt=0, lt=1)
    0.5
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise InputError(source, field, value, "must be a real number")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise InputError(source, field, value, "must be finite")
    for rule, limit in bounds.items():
        symbol, test = _BOUNDS[rule]
        if not test(number, limit):
            raise InputError(source, field, value, f"must be {symbol} {limit:g}")
    return number


def checked_number(source, field, value, rule, ok):
    """``value`` as a float if it is a finite real number that ``ok`` accepts, else :class:`InputError` with ``rule``.

    For a rule that :func:`real_number`'s bounds do not spell, such as an open
    interval stated as one (``"must be in (0, 1)"``).

    Parameters
    ----------
    source, field : str
        Names for the message, as for :func:`bounded_integer`.
    value : object
    rule : str
        The message's rule.
    ok : callable
        ``ok(value) -> bool``.

    Returns
    -------
    float

    Examples
    --------
    >>> checked_number("f", "rho", 0.5, "must be in (0, 1)", lambda v: 0 < v < 1)
    0.5
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or not ok(value):
        raise InputError(source, field, value, rule)
    return float(value)


def real_times(source, field, value, low=None, high=None):
    """``value`` as a float array of finite times, scalar or 1-D, inside ``low .. high``.

    Parameters
    ----------
    source, field : str
        Names for the message.
    value : float or array_like
        Real numbers only (no bool, complex or text).
    low, high : float, optional
        The span the times must lie in (both ends included).

    Returns
    -------
    numpy.ndarray
        Shape ``()`` or ``(N,)``, float.

    Raises
    ------
    InputError
        ``field.shape`` for more than one dimension, ``field`` for a value of
        another type, no time at all, a non-finite time or one outside the span
        (the first).
    """
    if isinstance(value, (str, bytes, bool, np.bool_, dict, set)):
        raise InputError(source, field, value, "must be a real number or a 1-D array of them")
    try:
        t = np.asarray(value)
    except (TypeError, ValueError):
        raise InputError(source, field, value, "must be a real number or a 1-D array of them") from None
    if t.dtype.kind not in "iuf":
        raise InputError(source, field, value, "must be a real number or a 1-D array of them")
    if t.ndim > 1:
        raise InputError(source, f"{field}.shape", t.shape, "must be a scalar or 1-D")
    if t.size == 0:
        raise InputError(source, field, value, "must not be empty")
    t = t.astype(float)
    bad = ~np.isfinite(t)
    if bad.any():
        raise InputError(source, field, float(t[bad].flat[0]), "must be finite")
    if low is not None:
        out = (t < low) | (t > high)
        if out.any():
            raise InputError(source, field, float(t[out].flat[0]), f"must lie in the span {low:g} .. {high:g} s")
    return t


def front_door(function=None, *, name=None):
    """Decorate a public function so that a call not fitting its signature raises :class:`InputError`.

    An unknown keyword, a missing argument or too many arguments is a
    ``TypeError`` in Python; here it is ``NAME: FIELD = VALUE: RULE`` like every
    other bad input. Only the call itself is checked, and only when it fails: a
    ``TypeError`` raised inside the function (a bug) stays one, and a call that
    fits costs nothing more.

    Parameters
    ----------
    function : callable, optional
        The function (the decorator used bare, ``@front_door``).
    name : str, optional
        Its name in messages (``@front_door(name="AdaptiveNotch")`` on an
        ``__init__``); default its qualified name.

    Returns
    -------
    callable

    Examples
    --------
    >>> @front_door
    ... def scale(x, factor=2.0):
    ...     return x * factor
    >>> scale(1.0, factr=3)
    Traceback (most recent call last):
    ...
    slosh.errors.InputError: scale: factr = 3: unknown keyword; known: x, factor
    """
    if function is None:
        return functools.partial(front_door, name=name)
    signature = inspect.signature(function)
    label = name or function.__qualname__

    @functools.wraps(function)
    def call(*args, **kwargs):
        try:
            return function(*args, **kwargs)
        except TypeError:
            _check_call(label, signature, args, kwargs)
            raise

    return call


def _check_call(label, signature, args, kwargs):
    """Raise the InputError of a call that does not bind to ``signature``; return if it binds."""
    try:
        signature.bind(*args, **kwargs)
        return
    except TypeError as error:
        reason = str(error)
    parameters = signature.parameters
    shown = [n for n in parameters if n != "self"]
    if not any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
        for key, value in kwargs.items():
            if key not in parameters:
                raise InputError(label, key, value, "unknown keyword; known: " + ", ".join(shown)) from None
    positional = [p for p in parameters.values() if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    bound = signature.bind_partial(*args, **kwargs) if len(args) <= len(positional) else None
    if bound is not None:
        for name, p in parameters.items():
            if name not in bound.arguments and p.default is p.empty and p.kind not in (p.VAR_POSITIONAL,
                                                                                        p.VAR_KEYWORD):
                raise InputError(label, name, MISSING, "required") from None
    raise InputError(label, "arguments", f"{len(args)} positional, keywords {sorted(kwargs)}", reason) from None
