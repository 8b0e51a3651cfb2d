"""One settings layer: pydantic models for every file a user writes.

Workflows, their steps' settings, fault campaigns and parameter files are each a
:class:`Settings` model: unknown keys are refused (``extra="forbid"``), types are strict (a
string or a boolean is not a number), bounds are ``Field`` constraints. :func:`validate` turns
the first validation error into the package's one-line bad-input message, naming the file and
the key path (``steps[1].warmup``), so the CLI exits 2 with that line and writes nothing.
Numbers must be finite (a NaN or an infinity in a settings file is refused).

A field holding an input file is :data:`InputFile`: the path is resolved against the folder
given as ``validate(..., base=folder)`` (the workflow file's) and must name an existing file.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, TypeVar

import yaml
from pydantic import AfterValidator, BaseModel, ConfigDict, ValidationError, ValidationInfo

from uavuq_bayes.errors import InputError

M = TypeVar("M", bound=BaseModel)


class Settings(BaseModel):
    """Base of every user-facing settings model: strict, closed, immutable."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


def _existing_file(value: str, info: ValidationInfo) -> str:
    base = Path((info.context or {}).get("base", "."))
    path = Path(value) if Path(value).is_absolute() else base / value
    if not path.is_file():
        raise ValueError(f"input file {value!r} not found")
    return str(path.resolve())


InputFile = Annotated[str, AfterValidator(_existing_file)]
"""A path to an existing file, relative to the settings file's folder; validated to absolute."""


def key_path(loc: tuple) -> str:
    """``("steps", 1, "warmup")`` -> ``"steps[1].warmup"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _allowed_keys(model: type[BaseModel], loc: tuple) -> list[str] | None:
    """The field names of the (nested) model that holds the key at ``loc``."""
    current: Any = model
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        if not (isinstance(current, type) and issubclass(current, BaseModel)):
            return None
        field = current.model_fields.get(part)
        if field is None:
            return None
        current = _model_in(field.annotation)
    if isinstance(current, type) and issubclass(current, BaseModel):
        return list(current.model_fields)
    return None


def _model_in(annotation) -> type[BaseModel] | None:
    """The BaseModel class in ``annotation`` (``Model``, ``Model | None``, ``list[Model]``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()) or ():
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def message(err: ValidationError, model: type[BaseModel], source: str, at: tuple = ()) -> str:
    """One line for the first error of ``err``: the source, the key path (below ``at``, where
    the validated mapping sits in its file) and what is wrong."""
    first = err.errors(include_url=False)[0]
    loc = tuple(first["loc"])
    where = f"{source}: {key_path(at + loc)}" if at + loc else source
    if first["type"] == "extra_forbidden":
        allowed = _allowed_keys(model, loc)
        known = f" (allowed: {', '.join(allowed)})" if allowed else ""
        return f"{source}: unknown key {key_path(at + loc)!r}{known}"
    if first["type"] == "missing":
        return f"{where}: required but not given"
    if first["type"] == "value_error":  # our own validators' messages name what they got
        return f"{where}: {first['ctx']['error']}"
    text = first["msg"]
    given = first.get("input")
    if not isinstance(given, Mapping | list):
        text += f", got {given!r}"
    return f"{where}: {text[0].lower()}{text[1:]}"


def validate(
    model: type[M], content: Any, source: str, *, at: tuple = (), base: str | Path | None = None
) -> M:
    """``model`` from ``content`` (a mapping read from YAML); :class:`InputError` naming the
    source and key on the first problem. ``at``: the key path of ``content`` in its file;
    ``base``: the folder relative :data:`InputFile` paths start from."""
    if content is None:
        content = {}
    if not isinstance(content, Mapping):
        where = f"{source}: {key_path(at)}" if at else source
        raise InputError(f"{where}: expected a mapping of settings, got {type(content).__name__}")
    context = {"base": Path(base) if base is not None else Path.cwd()}
    try:
        return model.model_validate(dict(content), context=context)
    except ValidationError as err:
        raise InputError(message(err, model, source, at)) from None


def read_yaml(path: str | Path, what: str = "settings file") -> dict:
    """A YAML file holding a mapping (empty file: ``{}``); :class:`InputError` otherwise."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: {what} not found")
    try:
        content = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise InputError(f"{path}: not valid YAML ({err})".replace("\n", " ")) from None
    if content is None:
        return {}
    if not isinstance(content, dict):
        raise InputError(f"{path}: expected a mapping, got {type(content).__name__}")
    return content
