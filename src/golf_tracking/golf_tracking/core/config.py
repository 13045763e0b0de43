"""Settings of the core configs as dataclass fields with metadata, so the nodes declare their ROS
parameters from the config class alone (one default, one range, one description per setting).

A config is a frozen dataclass whose tunable fields are made with :func:`setting`::

    @dataclass(frozen=True)
    class ForegroundConfig:
        threshold_sigmas: float = setting(4.0, "Colour-difference threshold, noise sigmas", lo=0.5, hi=50.0)

Fields made with plain defaults are internal constants: they are not exposed as parameters.
:func:`settings_of` lists the exposed ones; the node base (``golf_tracking.nodes.base``) turns each into a
parameter with a full ParameterDescriptor and builds the config from the values it read.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["Setting", "setting", "settings_of"]

_KEY = "golf_setting"


@dataclass(frozen=True)
class Setting:
    """One exposed setting of a config dataclass.

    name: field name (and parameter name unless ``param`` says otherwise); default: the field's default;
    description: one line with the unit; lo / hi: inclusive numeric range (None = unbounded);
    choices: allowed strings (None = any); read_only: structural (cannot change after start-up).
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = True
    param: str = ""

    @property
    def param_name(self) -> str:
        """ROS parameter name of this setting."""
        return self.param or self.name

    def check(self, value: Any) -> None:
        """Raise ValueError naming the setting when ``value`` is outside its range or choices."""
        if self.choices is not None and value not in self.choices:
            raise ValueError(f"{self.param_name}: {value!r} is not one of {self.choices}")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if value != value:  # NaN
                raise ValueError(f"{self.param_name}: NaN is not allowed")
            if self.lo is not None and value < self.lo:
                raise ValueError(f"{self.param_name}: {value!r} is below {self.lo}")
            if self.hi is not None and value > self.hi:
                raise ValueError(f"{self.param_name}: {value!r} is above {self.hi}")


def setting(default: Any, description: str, *, lo: float | None = None, hi: float | None = None,
            choices: Sequence[str] | None = None, read_only: bool = True, param: str = "") -> Any:
    """A dataclass field exposed as a node parameter (see the module docstring). ``default`` must be
    immutable (a number, bool, str or tuple)."""
    if isinstance(default, (list, dict, set)):
        raise TypeError("setting defaults must be immutable (use a tuple)")
    meta = {_KEY: Setting("", default, description, lo, hi,
                          tuple(choices) if choices is not None else None, read_only, param)}
    return dataclasses.field(default=default, metadata=meta)


def settings_of(config_cls: type) -> tuple[Setting, ...]:
    """The exposed settings of a config dataclass, in field order."""
    if not dataclasses.is_dataclass(config_cls):
        raise TypeError(f"{config_cls!r} is not a dataclass")
    out = []
    for f in dataclasses.fields(config_cls):
        s = f.metadata.get(_KEY)
        if s is not None:
            out.append(dataclasses.replace(s, name=f.name))
    return tuple(out)
