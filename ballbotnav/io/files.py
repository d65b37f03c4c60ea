"""Reading and validating input files, finding bundled data, writing outputs atomically.

Every input file goes through :func:`load_document`: YAML parsing (the C loader when
available), JSON-Schema validation (draft 2020-12, schemas in ``schemas/``) and a check that
every number is finite. All problems are collected and raised together as one
:class:`~ballbotnav.errors.InputError`, each naming the file and the field.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from functools import cache
from pathlib import Path
from typing import Any

import jsonschema
import referencing
import yaml

from ballbotnav.errors import InputError, Problem

__all__ = [
    "atomic_write",
    "blocked_by",
    "data_path",
    "duplicate_ids",
    "field_path",
    "json_text",
    "load_document",
    "load_yaml",
    "schema",
    "validate",
    "write_csv",
    "write_json",
]


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """The safe YAML loader (C when available) that also reads ``1e9`` as a number.

    YAML 1.1, which PyYAML follows, wants a dot in a float (``1.0e9``); YAML 1.2 and JSON do
    not, and a number that silently becomes a string would be refused as "expected number".
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9]+[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)
_LOADER = _Loader
_PACKAGE_DIR = Path(__file__).resolve().parents[1]


def data_path(kind: str, name: str = "") -> Path:
    """Path of bundled data: ``kind`` is ``"schemas"`` or ``"maps"``.

    An installed wheel carries the data inside the package; a source checkout (editable
    install) has it at the top of the repository, next to the package.
    """
    for base in (_PACKAGE_DIR / kind, _PACKAGE_DIR.parent / kind):
        if base.is_dir():
            return base / name if name else base
    raise FileNotFoundError(f"bundled {kind!r} directory not found next to {_PACKAGE_DIR}")


@cache
def schema(name: str) -> dict[str, Any]:
    """The JSON Schema ``schemas/<name>.schema.json``."""
    with open(data_path("schemas", f"{name}.schema.json"), encoding="utf-8") as fh:
        return json.load(fh)


@cache
def _registry() -> referencing.Registry:
    """Every bundled schema under its ``$id``, so that schemas can ``$ref`` one another."""
    resources = []
    for path in sorted(data_path("schemas").glob("*.schema.json")):
        with open(path, encoding="utf-8") as fh:
            document = json.load(fh)
        resources.append((document["$id"], referencing.Resource.from_contents(document)))
    return referencing.Registry().with_resources(resources)


def field_path(parts: Iterable[str | int]) -> str:
    """Format a JSON path as the file formats document it: ``obstacles[2].polygon``."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def load_yaml(path: str | os.PathLike[str]) -> Any:
    """Parse a YAML (or JSON) file; unreadable files and syntax errors raise :class:`InputError`."""
    source = str(path)
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise InputError.single(source, "", f"cannot read file: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError.single(source, "", "not a UTF-8 text file") from None
    if text.lstrip().startswith("{"):
        # JSON is YAML too, and json parses a generated 10^5-policy file ~100x faster than
        # the C YAML loader. YAML flow syntax (unquoted keys) is not JSON: then YAML decides.
        try:
            return json.loads(text)
        except ValueError:
            pass
    try:
        return yaml.load(text, Loader=_LOADER)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError.single(source, "", f"YAML syntax error{where}: {problem}") from None


def _describe_all(error: jsonschema.ValidationError) -> list[tuple[list[str | int], str]]:
    """Every problem one schema violation stands for: each missing field and each unknown
    field on its own line, anything else as :func:`_describe` puts it."""
    path: list[str | int] = list(error.absolute_path)
    if isinstance(error.instance, dict) and error.validator == "required":
        missing = [k for k in error.validator_value if k not in error.instance]
        return [([*path, k], "missing required field") for k in missing]
    if isinstance(error.instance, dict) and error.validator == "additionalProperties":
        allowed = set(error.schema.get("properties", {}))
        extra = sorted(str(k) for k in error.instance if k not in allowed)
        return [([*path, k], "unknown field") for k in extra]
    return [_describe(error)]


def _describe(error: jsonschema.ValidationError) -> tuple[list[str | int], str]:
    """A field path and a one-line message for one schema violation."""
    path: list[str | int] = list(error.absolute_path)
    validator, value = error.validator, error.validator_value
    if validator == "type":
        kinds = [_YAML_NAMES.get(k, k) for k in (value if isinstance(value, list) else [value])]
        return path, f"expected {' or '.join(kinds)}, got {_kind(error.instance)}"
    if validator == "minItems" and value == 1:
        return path, "must not be empty"
    if validator in ("minItems", "maxItems"):
        n = len(error.instance)
        bound = "at least" if validator == "minItems" else "at most"
        if value == error.schema.get("maxItems") == error.schema.get("minItems"):
            return path, f"needs exactly {value} values, got {n}"
        noun = error.schema.get("x-itemNoun", "items")
        return path, f"needs {bound} {value} {noun}, got {n}"
    if validator in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        op = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}
        return path, f"must be {op[validator]} {value}, got {error.instance!r}"
    if validator == "enum":
        return path, f"must be one of {', '.join(map(str, value))}, got {error.instance!r}"
    if validator == "oneOf" and isinstance(error.instance, dict):
        keys = error.schema.get("x-oneOfKeys")
        if keys:
            return path, f"needs exactly one of {', '.join(keys)}"
    if validator == "minLength":
        return path, "must not be empty"
    return path, error.message


# JSON-Schema type names as a YAML author knows them (the same words _kind uses).
_YAML_NAMES = {"object": "mapping", "array": "list"}


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "list"
    if isinstance(value, dict):
        return "mapping"
    return type(value).__name__


def _nonfinite(value: Any, path: tuple[str | int, ...] = ()) -> Iterator[tuple[str | int, ...]]:
    """Paths of NaN or infinite numbers anywhere in a parsed document."""
    if isinstance(value, float) and not math.isfinite(value):
        yield path
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _nonfinite(item, (*path, str(key)))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _nonfinite(item, (*path, i))


def _natural(field: str) -> list[str | int]:
    """Sort key putting ``policies[2]`` before ``policies[10]``."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", field)]


def validate(document: Any, schema_name: str, source: str) -> list[Problem]:
    """Every violation of ``schemas/<schema_name>.schema.json`` and every non-finite number."""
    validator = jsonschema.Draft202012Validator(schema(schema_name), registry=_registry())
    problems: dict[tuple[str, str], Problem] = {}
    for path in _nonfinite(document):
        field = field_path(path)
        problems[(field, "nan")] = Problem(source, field, "must be a finite number")
    for error in validator.iter_errors(document):
        if (
            error.validator == "type"
            and isinstance(error.instance, float)
            and not math.isfinite(error.instance)
        ):
            continue
        for path, message in _describe_all(error):
            field = field_path(path)
            problems.setdefault((field, message), Problem(source, field, message))
    return sorted(problems.values(), key=lambda p: (_natural(p.field), p.message))


def blocked_by(problems: Iterable[Problem]) -> Callable[..., bool]:
    """A test of whether a field already has a problem, itself or a field around it.

    ``blocked(field)`` also counts problems inside the field (its items and keys);
    ``blocked(field, inner=False)`` does not (a list is usable even if an item is bad).
    Semantic checks skip blocked fields, so that a file with schema errors still gets every
    other check, and no check trips over a value of the wrong type.
    """
    fields = {p.field for p in problems}

    def blocked(field: str, *, inner: bool = True) -> bool:
        if "" in fields or field in fields:
            return True
        around = any(field.startswith((f + ".", f + "[")) for f in fields)
        inside = inner and any(f.startswith((field + ".", field + "[")) for f in fields)
        return around or inside

    return blocked


def duplicate_ids(ids: Iterable[tuple[str, str]], source: str, key: str = "id") -> list[Problem]:
    """A problem for each repeated id; ``ids`` gives (field of the item, id) pairs."""
    first: dict[str, str] = {}
    problems = []
    for field, item_id in ids:
        if item_id in first:
            message = f"duplicate id {item_id!r} (also {first[item_id]})"
            problems.append(Problem(source, f"{field}.{key}", message))
        first.setdefault(item_id, field)
    return problems


def load_document(path: str | os.PathLike[str], schema_name: str) -> Any:
    """Load a YAML file and validate it; raises :class:`InputError` listing every problem."""
    document = load_yaml(path)
    problems = validate(document, schema_name, str(path))
    if problems:
        raise InputError(problems)
    return document


def atomic_write(path: str | os.PathLike[str], data: bytes | str) -> None:
    """Write a file so that readers see either the old content or the whole new one."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        # mkstemp makes the file private (0600); an output file gets the usual permissions.
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def json_text(document: Any) -> str:
    """A document as the JSON text the outputs use (2-space indent, trailing newline).

    Raises
    ------
    ValueError
        When a number is NaN or infinite (JSON has none).
    """
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike[str], document: Any) -> None:
    """Write a JSON document atomically (see :func:`json_text`)."""
    atomic_write(path, json_text(document))


def write_csv(
    path: str | os.PathLike[str], header: Sequence[str], rows: Iterable[Sequence[Any]]
) -> None:
    """Write a CSV file atomically; floats are written with ``repr`` precision."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    atomic_write(path, buffer.getvalue())
