"""What one option declares: its type, bounds, default and unit, and how a value is checked.

Every spec (:mod:`stereomatch.spec`) lists its knobs as :class:`Option` values; the registry
checks each given value through :meth:`Option.check`. Nothing here knows a method, a cost or a
step.
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

import numpy as np

__all__ = ["Option", "OptionError"]


class OptionError(ValueError):
    """A bad option value; the message names ``options.<method>.<key>`` and the value."""


#: A number that YAML 1.1 (PyYAML) reads as a string: an exponent without a dot, ``1e8``.
_YAML_EXPONENT = re.compile(r"^[+-]?\d+[eE][+-]?\d+$")

#: Largest magnitude of an ``int`` option: the compiled kernels and OpenCV take them as int32.
_INT32 = 2**31 - 1


def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _is_number(v) -> bool:
    return (_is_int(v) or isinstance(v, (float, np.floating))) and not isinstance(v, (bool, np.bool_))


@dataclasses.dataclass(frozen=True)
class Option:
    """A typed method or cost option.

    Attributes
    ----------
    default : Any
        Value used when the option is not given; ``None`` means "derived" (``doc`` says how)
        and makes ``None`` an accepted value.
    doc : str
        One line; says what the option does.
    kind : {'int', 'float', 'bool', 'str', 'window', 'windows', 'floats', 'shape', 'steps'}
        ``window``: a positive odd int, pixels, smaller than the image; ``windows``: a
        non-empty list of them; ``floats``: a list of positive numbers; ``shape``: an
        ``[h, w]`` pair of positive odd ints (or one odd int for a square); ``steps``: a list
        of distinct names from ``choices`` (possibly empty), in the order they run.
    lo, hi : float, optional
        Inclusive bounds (``lo_open``: ``lo`` exclusive).
    choices : tuple, optional
        Allowed values of a ``str`` (or ``shape``) option.
    unit : str
        Unit of the value ('' for none).
    nullable : bool
        Accept ``None`` even when the default is not None (an option that can be switched off).
    hook : bool
        A test hook (``reference``: the plain-numpy path of a compiled kernel): accepted by
        :func:`stereomatch.match`, but not a user option — not listed, not tuned, refused in a
        config and by the CLI's ``--set``.
    """

    default: Any
    doc: str
    kind: str = "float"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple | None = None
    unit: str = ""
    nullable: bool = False
    hook: bool = False

    def allowed(self) -> str:
        """The allowed values in words (for errors and the generated option tables)."""
        if self.kind == "steps":
            text = "list of " + ", ".join(map(str, self.choices or ()))
        elif self.choices is not None:
            text = " or ".join(repr(list(c)) if isinstance(c, tuple) else repr(c) for c in self.choices)
        elif self.kind in ("window", "windows"):
            text = "odd int >= 1" + (" (list)" if self.kind == "windows" else "")
        elif self.kind == "bool":
            text = "true or false"
        else:
            rng = []
            if self.lo is not None:
                rng.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
            if self.hi is not None:
                rng.append(f"<= {self.hi:g}")
            base = "int" if self.kind == "int" else ("list of numbers > 0" if self.kind == "floats" else "number")
            text = base + (" " + " and ".join(rng) if rng else "")
        return text + (" or null" if self.default is None or self.nullable else "")

    def check(self, value, where: str):
        """``value`` checked and normalised (lists become tuples); ``OptionError`` otherwise."""
        if value is None and (self.default is None or self.nullable):
            return None

        def bad(why: str = ""):
            shown = f"{value!r}" + (  # only for the text YAML 1.1 makes of an exponent without a dot
                " (a string: YAML reads 1e8 as text, write 1.0e+8)"
                if isinstance(value, str) and self.kind in ("int", "float") and _YAML_EXPONENT.match(value.strip())
                else ""
            )
            return OptionError(f"{where}={shown}: {why or 'must be ' + self.allowed()}")

        kind = self.kind
        if kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise bad()
            return bool(value)
        if kind == "steps":
            items = [value] if isinstance(value, str) else value
            if not isinstance(items, (list, tuple)) or not all(isinstance(v, str) for v in items):
                raise bad()
            unknown = [v for v in items if v not in (self.choices or ())]
            if unknown:
                raise bad(f"unknown step {unknown[0]!r}; steps: {list(self.choices or ())}")
            if len(set(items)) != len(items):
                raise bad("a step is listed twice")
            return tuple(items)
        if kind == "str":
            if not isinstance(value, str) or (self.choices is not None and value not in self.choices):
                raise bad()
            return value
        if kind in ("int", "float"):
            if not (_is_int(value) if kind == "int" else _is_number(value)) or not math.isfinite(value):
                raise bad()
            if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
                raise bad()
            if self.hi is not None and value > self.hi:
                raise bad()
            if kind == "int" and not -_INT32 <= value <= _INT32:  # the kernels' int32: no wrap-around
                raise bad(f"must be {self.allowed()}, at most {_INT32} in size")
            return int(value) if kind == "int" else float(value)
        if kind == "window":
            if not _is_int(value) or value < 1 or value % 2 == 0:
                raise bad()
            return int(value)
        if kind == "shape":
            pair = (value, value) if _is_int(value) else tuple(value) if isinstance(value, (list, tuple)) else ()
            if len(pair) != 2 or not all(_is_int(v) and v >= 1 and v % 2 for v in pair):
                raise bad()
            pair = (int(pair[0]), int(pair[1]))
            if self.choices is not None and pair not in self.choices:
                raise bad()
            return pair
        if kind in ("windows", "floats"):
            items = (value,) if _is_number(value) else value
            if not isinstance(items, (list, tuple)) or not items:
                raise bad()
            if kind == "windows":
                if not all(_is_int(v) and v >= 1 and v % 2 for v in items):
                    raise bad()
                return tuple(int(v) for v in items)
            if not all(_is_number(v) and math.isfinite(v) and v > 0 for v in items):
                raise bad()
            return tuple(float(v) for v in items)
        raise TypeError(f"unknown option kind {kind!r}")

    def widest_window(self, value) -> int:
        """The largest window side this option's (checked) value asks for (0 if not a window)."""
        if value is None:
            return 0
        if self.kind == "window":
            return value
        if self.kind == "windows":
            return max(value)
        if self.kind == "shape":
            return max(value)
        return 0
