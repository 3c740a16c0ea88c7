"""The shared base of every seawatch config model: strict pydantic models, YAML reading, and
error messages that name the file, the field path and the reason.

Every YAML-backed model (platform configs, processing and tracking sections, scenarios) is
validated by :func:`validate_model`, so a misspelled field reads the same everywhere::

    configs/bad.yaml: tracking.lidar.position_sigma: unknown field (misspelled?)
"""

from __future__ import annotations

from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

__all__ = [
    "ConfigError",
    "StrictModel",
    "PositiveFloat",
    "NonNegativeFloat",
    "FiniteFloat",
    "read_yaml",
    "validate_model",
]

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class ConfigError(ValueError):
    """A config file or dict that does not validate; the message names file, field and reason."""


class StrictModel(BaseModel):
    """A frozen pydantic model that rejects unknown fields and validates its defaults; a number
    field takes numbers only (YAML ``rate_hz: true`` or ``"10"`` is an error, not 1.0 or 10)."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    @model_validator(mode="before")
    @classmethod
    def _numbers_are_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for name, value in data.items():
                field = cls.model_fields.get(name) if isinstance(name, str) else None
                if field is not None and isinstance(value, bool | str) and _numeric(field.annotation):
                    shown = str(value).lower() if isinstance(value, bool) else repr(value)
                    raise ValueError(f"{name}: expected a number, got {shown}")
        return data


def _numeric(annotation: Any) -> bool:
    """Whether a field's type is a number (int or float, optional or annotated), not a bool or text."""
    origin = get_origin(annotation)
    if origin is Annotated:
        return _numeric(get_args(annotation)[0])
    if origin in (Union, UnionType):
        args = [a for a in get_args(annotation) if a is not type(None)]
        return bool(args) and all(_numeric(a) for a in args)
    return annotation in (int, float)


def _format_location(data: Any, loc: tuple) -> str:
    """``('sensors', 0, 'camera', 'fx')`` -> ``sensors[0] (camera 'front').fx``."""
    parts: list[str] = []
    node = data
    i = 0
    while i < len(loc):
        key = loc[i]
        if isinstance(key, int):
            label = f"[{key}]"
            item = node[key] if isinstance(node, list) and key < len(node) else None
            if isinstance(item, dict) and "type" in item and i + 1 < len(loc) and loc[i + 1] == item.get("type"):
                name = item.get("name")
                label += f" ({item['type']}" + (f" {name!r})" if name else ")")
                i += 1  # skip the discriminator tag pydantic inserts
            parts.append(label)
            node = item
        else:
            parts.append(("." if parts else "") + str(key))
            node = node.get(key) if isinstance(node, dict) else None
        i += 1
    return "".join(parts) or "<root>"


def validate_model(model: type[BaseModel], data: Any, source: str, error: type[ConfigError] = ConfigError):
    """Validate ``data`` into ``model``; on failure raise ``error`` naming source, field path, reason.

    Shared by every YAML-backed model of seawatch (configs, scenarios).
    """
    if not isinstance(data, dict):
        raise error(f"{source}: expected a mapping at the top level, got {type(data).__name__}")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            where = _format_location(data, tuple(err["loc"]))
            msg = "unknown field (misspelled?)" if err["type"] == "extra_forbidden" \
                else str(err["msg"]).removeprefix("Value error, ")
            lines.append(f"{source}: {where}: {msg}")
        raise error("\n".join(lines)) from None


def read_yaml(path: Path, error: type[ConfigError] = ConfigError) -> Any:
    """Parse a YAML file safely (no Python object tags); errors name the file, line and column."""
    if not path.is_file():
        raise error(f"{path}: no such file")
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise error(f"{path}:{where} invalid YAML: {getattr(exc, 'problem', exc)}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not a UTF-8 text file ({exc.reason})") from None


