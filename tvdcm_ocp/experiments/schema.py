"""Strict reading of YAML mappings into typed values, with errors that name the field.

Only layer 5 (experiments) reads raw dicts; everything it builds from them is a
frozen dataclass handed to the inner layers.
"""

from __future__ import annotations

import functools
import math
import re
from typing import Any

from tvdcm_ocp.errors import ConfigError

_REQUIRED = object()
NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")  # a plain folder name, never "." or ".."


def _type_name(value: Any) -> str:
    return type(value).__name__


def excerpt(value: Any, limit: int = 60, quote: bool = True) -> str:
    """``repr(value)`` (``str`` when not quote) cut to about ``limit`` characters: values quoted in
    messages come from the user and may be megabytes long."""
    text = repr(value) if quote else str(value)
    if len(text) <= limit:
        return text
    return f"{text[:limit - 20]}...{text[-8:]} ({len(text)} characters)"


def check_name(value: Any, field: str) -> str:
    """A name used as a folder under the results root: 1-100 of A-Z a-z 0-9 _ . -, not starting
    with '.' or '-' (so never '.', '..' or a hidden folder)."""
    if not isinstance(value, str):
        raise ConfigError(field, f"must be a string, got {_type_name(value)} {excerpt(value)}")
    if not NAME_PATTERN.fullmatch(value):
        raise ConfigError(field, f"must be a plain name of 1 to 100 letters, digits, '_', '.' or '-' that does "
                                 f"not start with '.' or '-'; got {excerpt(value)}")
    return value


class Section:
    """A YAML mapping being read. Every key must be consumed; :meth:`done` rejects the rest."""

    def __init__(self, data: Any, path: str):
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(path or "<root>", f"must be a mapping, got {_type_name(data)}")
        self.data = data
        self.path = path
        self._used: set[str] = set()

    def _field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = _REQUIRED) -> Any:
        self._used.add(key)
        if key not in self.data:
            if default is _REQUIRED:
                raise ConfigError(self._field(key), "is required")
            return default
        return self.data[key]

    def number(self, key: str, default: Any = _REQUIRED, *, positive: bool = False,
               nonnegative: bool = False, minimum: float | None = None,
               maximum: float | None = None) -> float:
        value = self.raw(key, default)
        return check_number(value, self._field(key), positive=positive, nonnegative=nonnegative,
                            minimum=minimum, maximum=maximum)

    def optional_number(self, key: str, **kw) -> float | None:
        if self.data.get(key) is None:
            self._used.add(key)
            return None
        return self.number(key, **kw)

    def integer(self, key: str, default: Any = _REQUIRED, *, minimum: int | None = None) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(self._field(key), f"must be an integer, got {_type_name(value)} {excerpt(value)}")
        if minimum is not None and value < minimum:
            raise ConfigError(self._field(key), f"must be >= {minimum}, got {excerpt(value)}")
        if abs(value) > MAX_INTEGER:
            raise ConfigError(self._field(key), f"must be at most 2^53 in size (no count or seed of a config is "
                                                f"larger), got an integer of {value.bit_length()} bits")
        return value

    def boolean(self, key: str, default: Any = _REQUIRED) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise ConfigError(self._field(key), f"must be true or false, got {excerpt(value)}")
        return value

    def string(self, key: str, default: Any = _REQUIRED, *, choices: tuple[str, ...] | None = None) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise ConfigError(self._field(key), f"must be a string, got {_type_name(value)} {excerpt(value)}")
        if choices is not None and value not in choices:
            raise ConfigError(self._field(key), f"must be one of {', '.join(choices)}; got {excerpt(value)}")
        return value

    def vector(self, key: str, length: int | None = None, default: Any = _REQUIRED) -> tuple[float, ...]:
        value = self.raw(key, default)
        return check_vector(value, self._field(key), length)

    def section(self, key: str, required: bool = False) -> "Section":
        value = self.raw(key, _REQUIRED if required else None)
        return Section(value, self._field(key))

    def sections(self, key: str, default: Any = _REQUIRED) -> list["Section"]:
        value = self.raw(key, default)
        if not isinstance(value, list):
            raise ConfigError(self._field(key), f"must be a list, got {_type_name(value)}")
        return [Section(v, f"{self._field(key)}[{i}]") for i, v in enumerate(value)]

    def done(self) -> None:
        unknown = sorted((k for k in self.data if k not in self._used), key=str)
        if unknown:
            known = ", ".join(sorted(self._used)) or "none"
            raise ConfigError(self._field(excerpt(unknown[0], 60, quote=False)),
                              f"unknown key (known keys here: {known})")


def build(sec: "Section", cls, **kwargs):
    """``cls(**kwargs)``: a frozen dataclass that validates itself; its ConfigError is raised again
    naming the field under the section's YAML path (its own field name is the last component)."""
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{sec.path}.{exc.field.split('.')[-1]}", exc.reason) from None


# Every number a config holds is a physical quantity in SI units (m, s, kg, N, rad) or a weight: none
# of a humanoid's is beyond +-MAGNITUDE, so a larger one (1e308) is a typo or an attack, refused
# before it can overflow into a log. Where the reading code states no range, the kinds of quantity
# below have their own, matched on the field's last two path components (first match wins).
MAGNITUDE = 1e9
MAX_INTEGER = 2 ** 53  # integers a double holds exactly
PHYSICAL_RANGES: tuple[tuple[str, float, float, str], ...] = (
    (r"(.*\.)?friction", 0.01, 5.0, "a Coulomb friction coefficient"),
    (r"(.*\.)?step_adjustment\.trigger", 0.0, 0.5, "a DCM error [m]"),
    (r"(.*\.)?step_adjustment\.\w*weight", 0.0, 1e6, "a weight of the step adjustment QP"),
    (r"(.*\.)?dcm\.k_(xi|Xi)", 0.0, 100.0, "a DCM feedback gain [1/s]"),
    (r"(.*\.)?dcm\.integral_limit", 0.0, 1.0, "a DCM integral bound [m]"),
    (r"(.*\.)?(k|kp|kd)_\w+", 0.0, 1e4, "a feedback gain"),
    (r"(.*\.)?(\w*_weight|w_\w+)", 0.0, MAGNITUDE, "a weight"),
)
_RANGES = tuple((re.compile(p), lo, hi, what) for p, lo, hi, what in PHYSICAL_RANGES)


@functools.lru_cache(maxsize=4096)  # fields repeat across the cases of a sweep
def _physical_range(field: str) -> tuple[float, float, str] | None:
    tail = ".".join(re.sub(r"\[\d+\]$", "", part) for part in field.split(".")[-2:])
    return next(((lo, hi, what) for rx, lo, hi, what in _RANGES if rx.fullmatch(tail)), None)


def check_number(value: Any, field: str, *, positive: bool = False, nonnegative: bool = False,
                 minimum: float | None = None, maximum: float | None = None) -> float:
    """``value`` as a finite float within the bounds given, and, where the caller gives no bound, within
    the physical range of its kind (:data:`PHYSICAL_RANGES`) and +-:data:`MAGNITUDE`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field, f"must be a number, got {_type_name(value)} {excerpt(value)}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond the float range
        raise ConfigError(field, f"must be finite, got an integer of {value.bit_length()} bits") from None
    if not math.isfinite(value):
        raise ConfigError(field, f"must be finite, got {value}")
    if positive and value <= 0:
        raise ConfigError(field, f"must be positive, got {value:g}")
    if nonnegative and value < 0:
        raise ConfigError(field, f"must be non-negative, got {value:g}")
    if minimum is not None and value < minimum:
        raise ConfigError(field, f"must be >= {minimum:g}, got {value:g}")
    if maximum is not None and value > maximum:
        raise ConfigError(field, f"must be <= {maximum:g}, got {value:g}")
    kind = _physical_range(field)
    if kind is not None and (maximum is None or minimum is None):
        lo, hi, what = kind
        if not (lo if minimum is None else -math.inf) <= value <= (hi if maximum is None else math.inf):
            raise ConfigError(field, f"must be in [{lo:g}, {hi:g}] ({what}), got {value:g}")
    if (maximum is None and value > MAGNITUDE) or (minimum is None and value < -MAGNITUDE):
        raise ConfigError(field, f"must be within +-{MAGNITUDE:g} (SI units: no physical quantity of a config "
                                 f"is larger), got {value:g}")
    return value


def check_vector(value: Any, field: str, length: int | None = None) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(field, f"must be a list of numbers, got {_type_name(value)} {excerpt(value)}")
    if length is not None and len(value) != length:
        raise ConfigError(field, f"must have {length} values, got {len(value)}")
    return tuple(check_number(v, f"{field}[{i}]") for i, v in enumerate(value))
