# Copyright 2026 The tdirb_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The one range check of the project: is a value a finite number inside its allowed range.

Bearing keys, load cases, message fields and monitor parameters all call
:func:`number_problem`; each caller raises its own exception type with the text it returns,
so every range error reads the same wherever it is found.
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Optional


def number_problem(name: str, value: Any, unit: str, lo: float = -math.inf,
                   hi: float = math.inf, *, lo_open: bool = False, integer: bool = False,
                   magnitude: Optional[float] = None) -> Optional[str]:
    """
    Return why ``value`` is not an acceptable ``name``, or None when it is.

    Parameters
    ----------
    name : str
        How the value is called, for the message.
    value : any
        The value to check.
    unit : str
        Its unit, for the message.
    lo, hi : float
        Allowed range, ``[lo, hi]``.
    lo_open : bool
        The range is ``(lo, hi]``.
    integer : bool
        The value must be a whole number.
    magnitude : float, optional
        Largest accepted ``|value|``; beyond it the value is called a unit mistake.

    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return f'{name} must be a number [{unit}], not {value!r}'
    if not math.isfinite(value):
        return f'{name} is not finite ({value!r})'
    if integer and int(value) != value:
        return f'{name} must be an integer, not {value!r}'
    if magnitude is not None and abs(value) > magnitude:
        return (f'{name} = {value:g} {unit} is beyond the accepted magnitude {magnitude:g} '
                f'{unit} (a unit mistake?)')
    low_ok = value > lo if lo_open else value >= lo
    if not (low_ok and value <= hi):
        bracket = '(' if lo_open else '['
        shown = f' [{unit}]' if unit and unit != '-' else ''
        return f'{name} = {value!r} is out of range {bracket}{lo:g}, {hi:g}]{shown}'
    return None
