"""Parameter tables: one spec per node, from which declaration, descriptors and checks derive.

Every Myrmex node describes its parameters once, as a :class:`ParamTable` of
:class:`ParamSpec` rows. The table gives the defaults, checks a set of values (types,
ranges, choices and cross-field rules) with messages that name the parameter, and declares
the parameters on a node with full descriptors. The same check runs at start-up and on
every runtime change, so an invalid value is refused with a reason either way.

This module imports no ROS package at import time; :meth:`ParamTable.declare` takes the
node as an argument and loads ``rcl_interfaces`` (a message package) only when called.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
import math
from types import MappingProxyType
from typing import Any

__all__ = ['ParamHandle', 'ParamSpec', 'ParamTable', 'ParameterConfigError', 'Scalar']

Scalar = bool | int | float | str
Value = Scalar | list[float] | list[int] | list[str] | list[bool]
CrossCheck = Callable[[Mapping[str, Any]], list[str]]


class ParameterConfigError(ValueError):
    """A parameter value, or a combination of values, is invalid."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a node.

    Attributes:
        name: parameter name as seen by ``ros2 param``.
        default: default value; its Python type fixes the parameter type.
        description: what the parameter does, with its unit.
        range: inclusive ``(low, high)`` for numbers, or ``None``.
        step: range step for descriptors (``0`` means continuous).
        read_only: structural values (geometry, ports, rates) that cannot change at runtime.
        choices: allowed values of a string parameter, or ``None``.
        finite: reject NaN and infinity in float values (and float lists).
    """

    name: str
    default: Value
    description: str
    range: tuple[float, float] | None = None
    step: float = 0.0
    read_only: bool = False
    choices: tuple[str, ...] | None = None
    finite: bool = True

    def allowed(self) -> str:
        """The values this parameter takes, in words: ``'a float in [0.0, 0.2]'``."""
        is_list = isinstance(self.default, list)
        sample = self.default[0] if isinstance(self.default, list) and self.default \
            else self.default
        kind = type(sample).__name__
        if is_list:
            text, each = (f'a list of {kind}' if self.default else 'a list'), ', each'
        else:
            text, each = ('an int' if kind == 'int' else f'a {kind}'), ''
        if self.choices is not None:
            return f'{text}{each or ","} one of {", ".join(self.choices)}'
        if self.range is not None and kind in ('int', 'float'):
            return f'{text}{each} in [{self.range[0]}, {self.range[1]}]'
        if kind == 'float' and self.finite:
            return f'{text}, each finite' if is_list else 'a finite float'
        return text

    def check(self, value: Any) -> list[str]:
        """Return the reasons ``value`` is not acceptable for this parameter (empty if valid)."""
        errors: list[str] = []
        expected = type(self.default)
        if isinstance(self.default, list):
            if not isinstance(value, list | tuple):
                return [f'{self.name}: expected a list, got {value!r}']
            items = list(value)
        else:
            ok = isinstance(value, expected) and not (
                expected is not bool and isinstance(value, bool))
            if expected is float and isinstance(value, int) and not isinstance(value, bool):
                ok = True
            if not ok:
                return [f'{self.name}: expected {expected.__name__}, got {value!r}']
            items = [value]
        for item in items:
            if isinstance(item, float) and self.finite and not math.isfinite(item):
                errors.append(f'{self.name}: must be finite, got {item!r}')
            elif self.range is not None and isinstance(item, int | float) and not isinstance(
                    item, bool):
                low, high = self.range
                if not low <= item <= high:
                    errors.append(f'{self.name}: {item!r} is outside [{low}, {high}]')
            if self.choices is not None and item not in self.choices:
                errors.append(f'{self.name}: {item!r} is not one of {", ".join(self.choices)}')
        return errors


class ParamHandle:
    """The live values of a node's parameters, kept valid by the table's checks."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        self._values: Mapping[str, Any] = MappingProxyType(dict(values))

    @property
    def values(self) -> Mapping[str, Any]:
        """Current values, read-only; replaced as a whole on every accepted change."""
        return self._values

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def _replace(self, values: Mapping[str, Any]) -> None:
        self._values = MappingProxyType(dict(values))


class ParamTable:
    """The parameter specs of one node, plus cross-field rules."""

    def __init__(self, specs: Sequence[ParamSpec],
                 cross_checks: Sequence[CrossCheck] = ()) -> None:
        names = [s.name for s in specs]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            msg = f'duplicate parameter names: {", ".join(duplicates)}'
            raise ParameterConfigError(msg)
        self.specs: tuple[ParamSpec, ...] = tuple(specs)
        self.cross_checks: tuple[CrossCheck, ...] = tuple(cross_checks)
        self._by_name = {s.name: s for s in self.specs}

    def __getitem__(self, name: str) -> ParamSpec:
        return self._by_name[name]

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(self.specs)

    def defaults(self) -> dict[str, Value]:
        """Default value of every parameter."""
        return {s.name: s.default for s in self.specs}

    def check(self, values: Mapping[str, Any]) -> list[str]:
        """Return every reason the complete set ``values`` is invalid (empty if valid)."""
        errors: list[str] = []
        for name in values:
            if name not in self._by_name:
                errors.append(f'{name}: unknown parameter')
        for spec in self.specs:
            if spec.name not in values:
                errors.append(f'{spec.name}: missing')
            else:
                errors.extend(spec.check(values[spec.name]))
        if not errors:
            for rule in self.cross_checks:
                errors.extend(rule(values))
        return errors

    def validated(self, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Defaults updated with ``overrides``, checked; raises :class:`ParameterConfigError`."""
        values: dict[str, Any] = dict(self.defaults())
        values.update(overrides or {})
        errors = self.check(values)
        if errors:
            msg = 'invalid parameters: ' + '; '.join(errors)
            raise ParameterConfigError(msg)
        return values

    def declare(
        self,
        node: Any,
        on_change: Callable[[Mapping[str, Any]], None] | None = None,
    ) -> ParamHandle:
        """Declare every parameter on ``node`` with its descriptor and return the live values.

        Start-up values (defaults, YAML files, ``parameter_overrides``) are checked as a whole;
        an invalid set raises :class:`ParameterConfigError` naming each offending parameter.
        Later changes through the parameter services go through the same check and are
        refused with the reason; accepted changes replace ``ParamHandle.values`` and then call
        ``on_change`` with the new values.

        Args:
            node: an ``rclpy.node.Node``.
            on_change: called after an accepted runtime change.
        """
        from rcl_interfaces.msg import (
            FloatingPointRange,
            IntegerRange,
            ParameterDescriptor,
            SetParametersResult,
        )

        for spec in self.specs:
            descriptor = ParameterDescriptor(
                description=spec.description,
                read_only=spec.read_only,
            )
            if spec.choices:
                descriptor.additional_constraints = 'one of: ' + ', '.join(spec.choices)
            if spec.range is not None and not isinstance(spec.default, bool | list | str):
                low, high = spec.range
                if isinstance(spec.default, int):
                    descriptor.integer_range = [
                        IntegerRange(from_value=int(low), to_value=int(high), step=int(spec.step))]
                else:
                    descriptor.floating_point_range = [FloatingPointRange(
                        from_value=float(low), to_value=float(high), step=float(spec.step))]
            try:
                node.declare_parameter(spec.name, spec.default, descriptor)
            except Exception as exc:
                # rclpy's parameter exceptions, without naming rclpy here; anything else is a
                # programming error and propagates unchanged.
                if not (isinstance(exc, TypeError | ValueError)
                        or type(exc).__module__.startswith('rclpy')):
                    raise
                msg = f'invalid parameters: {spec.name}: {exc}'
                raise ParameterConfigError(msg) from None
        values = {s.name: node.get_parameter(s.name).value for s in self.specs}
        values = {k: (list(v) if isinstance(v, tuple | list) else v) for k, v in values.items()}
        errors = self.check(values)
        if errors:
            msg = 'invalid parameters: ' + '; '.join(errors)
            raise ParameterConfigError(msg)
        handle = ParamHandle(values)

        def _on_set(params: list[Any]) -> Any:
            proposed = dict(handle.values)
            for param in params:
                if param.name not in self._by_name:
                    continue
                value = param.value
                proposed[param.name] = list(value) if isinstance(value, tuple | list) else value
            reasons = self.check(proposed)
            if reasons:
                return SetParametersResult(successful=False, reason='; '.join(reasons))
            handle._replace(proposed)
            if on_change is not None:
                on_change(handle.values)
            return SetParametersResult(successful=True)

        node.add_on_set_parameters_callback(_on_set)
        return handle
