"""argparse types from the parameter specs: the command lines admit what the parameter files do.

:func:`float_in` is the one bounded-float type of every command line (``walker``, ``walker can``);
:func:`float_spec` takes its range from a dataclass field's :func:`~walker_config.spec`.
"""

from __future__ import annotations

import argparse
import math

from .spec import param_specs

__all__ = ["NONNEGATIVE", "POSITIVE", "FloatIn", "float_in", "float_spec"]


def _g(x: float) -> str:
    return f"{x:g}"


class FloatIn:
    """The argparse type of :func:`float_in`; ``limits`` says the range (``> 0``, ``in [0, 2]``)."""

    def __init__(self, lo: float | None, hi: float | None, lo_open: bool, label: str, unit: str):
        if lo is None and hi is None:
            raise ValueError("float_in: give lo, hi or both")
        self.lo, self.hi, self.lo_open, self.label, self.unit = lo, hi, lo_open, label, unit
        if lo is not None and hi is not None:
            self.limits = f"in {'(' if lo_open else '['}{_g(lo)}, {_g(hi)}]"
        elif lo is not None:
            self.limits = f"{'>' if lo_open else '>='} {_g(lo)}"
        else:
            self.limits = f"<= {_g(hi)}"

    def admits(self, value: float) -> bool:
        """Whether ``value`` is in range (NaN never is)."""
        if self.lo is not None and not (value > self.lo if self.lo_open else value >= self.lo):
            return False
        return self.hi is None or value <= self.hi

    def __call__(self, text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not self.admits(value):
            raise argparse.ArgumentTypeError(f"{self.label + ' ' if self.label else ''}must be a number "
                                             f"{self.limits}{' ' + self.unit if self.unit else ''}, "
                                             f"got {text!r}")
        return value

    def __repr__(self) -> str:
        return f"float_in({self.limits})"


def float_in(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False, label: str = "",
             unit: str = "") -> FloatIn:
    """An argparse type: a float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``; a bound of None is
    none), else ``"[label ]must be a number <range>[ unit], got '<text>'"``. No finiteness check: ``inf``
    passes a bound it satisfies, as ``float`` would."""
    return FloatIn(lo, hi, lo_open, label, unit)


def float_spec(cls: type, name: str, *, label: str = "", unit: bool = False) -> FloatIn:
    """:func:`float_in` with the range of the parameter spec ``cls.name`` (walker_config.spec), so the
    command line admits what the parameter files do; ``unit``: name the spec's unit in the message."""
    s = param_specs(cls)[name]
    return float_in(s["lo"], s["hi"], lo_open=s["lo_open"], label=label, unit=s["unit"] if unit else "")


POSITIVE = float_in(0.0, lo_open=True)  # "must be a number > 0"
NONNEGATIVE = float_in(0.0)  # "must be a number >= 0"
