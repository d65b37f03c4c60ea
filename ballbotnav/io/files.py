"""Reading and validating input files, finding bundled data, writing outputs atomically.

Every input file goes through :func:`load_document`: YAML parsing (the C loader when
available), JSON-Schema validation (draft 2020-12, schemas in ``schemas/``) and a check that
every number is finite. All problems are collected and raised together as one
:class:`~ballbotnav.errors.InputError`, each naming the file and the field.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import os
import re
import reprlib
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from functools import cache, cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ballbotnav.errors import InputError, Problem, field_path
from ballbotnav.io.parsing import DuplicateKeys, parse_json, parse_yaml
from ballbotnav.io.schema_predicate import Predicate, compile_predicate

if TYPE_CHECKING:
    import jsonschema
    import referencing

__all__ = [
    "atomic_write",
    "blocked_by",
    "data_path",
    "duplicate_ids",
    "field_path",
    "json_text",
    "load_document",
    "load_yaml",
    "quote",
    "read_bytes",
    "read_text",
    "schema",
    "validate",
    "write_csv",
    "write_json",
]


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
    import referencing

    resources = []
    for path in sorted(data_path("schemas").glob("*.schema.json")):
        with open(path, encoding="utf-8") as fh:
            document = json.load(fh)
        resources.append((document["$id"], referencing.Resource.from_contents(document)))
    return referencing.Registry().with_resources(resources)


MAX_FILE_BYTES = 256 * 2**20
"""Largest input file read (a generated 10^5-policy file is about 8 MB)."""


def _file_kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def _read_at_most(fh: io.BufferedReader, size: int, limit: int) -> bytes:
    """Up to ``limit + 1`` bytes of a file said to hold ``size``: one read of that size (a
    single ``read(limit + 1)`` would allocate the whole limit for a small file), then, should
    there be more (a file of /proc says 0, a file may grow), 1 MiB at a time."""
    first = min(size, limit) + 1
    data = fh.read(first)
    if len(data) < first:
        return data
    parts, total = [data], len(data)
    while total <= limit:
        chunk = fh.read(min(2**20, limit + 1 - total))
        if not chunk:
            break
        parts.append(chunk)
        total += len(chunk)
    return b"".join(parts)


def read_bytes(
    path: str | os.PathLike[str],
    role: str = "input file",
    limit: int = MAX_FILE_BYTES,
    *,
    named_in: tuple[str, str] | None = None,
    shown_as: str | None = None,
) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes.

    A path that names no regular file (a directory, a FIFO, a device) is refused before it is
    opened for reading: reading a FIFO or ``/dev/zero`` would never end. ``role`` names the
    argument in the message about an empty path (e.g. ``MAP``).

    A problem names the file itself, unless the path comes from a field of another file
    (a map_server YAML's ``image``): ``named_in`` is then that file and field, and the problem
    is reported there as ``cannot read NAME: why``, NAME being ``shown_as`` (default: the path).

    Raises
    ------
    InputError
        Naming the file (or ``role`` for an empty path) and what is wrong.
    """
    source = os.fspath(path)
    if isinstance(source, bytes) or source == "":
        raise InputError.single(role, "", "empty path: give a file name")

    def refuse(why: str, plain: str | None = None) -> InputError:
        if named_in is None:
            return InputError.single(source, "", why if plain is None else plain)
        return InputError.single(*named_in, f"cannot read {_short(shown_as or source)}: {why}")

    def unreadable(exc: OSError | ValueError) -> InputError:
        why = str(exc.strerror or exc) if isinstance(exc, OSError) else str(exc)
        return refuse(why, f"cannot read file: {why}")

    try:
        before = os.stat(source)
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        raise unreadable(exc) from None
    if not stat.S_ISREG(before.st_mode):
        raise refuse(f"not a regular file ({_file_kind(before.st_mode)})")
    try:
        # O_NONBLOCK: should the path become a FIFO after the check, opening it does not wait.
        fd = os.open(
            source, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
        )
    except OSError as exc:
        raise unreadable(exc) from None
    with os.fdopen(fd, "rb") as fh:
        now = os.fstat(fh.fileno())
        if not stat.S_ISREG(now.st_mode):
            raise refuse(f"not a regular file ({_file_kind(now.st_mode)})")
        if now.st_size > limit:
            raise refuse(f"file too large ({now.st_size} bytes; at most {limit})")
        try:
            data = _read_at_most(fh, now.st_size, limit)
        except OSError as exc:  # a "regular" file of /proc that cannot be read (EIO, EAGAIN)
            raise unreadable(exc) from None
    if len(data) > limit:
        raise refuse(f"file too large (more than {limit} bytes)")
    return data


def read_text(path: str | os.PathLike[str], role: str = "input file") -> str:
    """The text of a regular UTF-8 file of at most :data:`MAX_FILE_BYTES` (read by
    :func:`read_bytes`, which refuses what is not a regular file before opening it).

    Raises
    ------
    InputError
        Naming the file (or ``role`` for an empty path) and what is wrong.
    """
    data = read_bytes(path, role)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        message = f"not a UTF-8 text file (at byte {exc.start})"
        raise InputError.single(os.fspath(path), "", message) from None


def load_yaml(path: str | os.PathLike[str], role: str = "input file") -> Any:
    """Parse a YAML (or JSON) file (see :mod:`ballbotnav.io.parsing` for the limits).

    Raises
    ------
    InputError
        For an unreadable file, a syntax error or a document past a limit.
    """
    text = read_text(path, role)
    source = os.fspath(path)
    if text.lstrip().startswith(("{", "[")):
        # JSON is YAML too, and json parses a generated 10^5-policy file ~100x faster than
        # the C YAML loader. YAML flow syntax (unquoted keys) is not JSON: then YAML decides.
        document = parse_json(text, source)
        if document is not NotImplemented:
            return document
    return parse_yaml(text, source)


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
        return path, f"must be {op[validator]} {value}, got {quote(error.instance)}"
    if validator == "enum":
        options = ", ".join(map(_literal, value))
        return path, f"must be one of {options}, got {quote(error.instance)}"
    if validator == "oneOf" and isinstance(error.instance, dict):
        keys = error.schema.get("x-oneOfKeys")
        if keys:
            return path, f"needs exactly one of {', '.join(keys)}"
    if validator == "minLength":
        return path, "must not be empty"
    if validator == "maxLength":
        return path, f"must be at most {value} characters, got {len(error.instance)}"
    return path, f"not accepted by the schema ({validator} {quote(value)})"


def _literal(value: Any) -> str:
    """An option of an enum as a YAML author writes it (``true``, not ``True``)."""
    if value is None or isinstance(value, bool):
        return json.dumps(value)
    return str(value)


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


def _scan(
    value: Any, path: tuple[str | int, ...] = ()
) -> Iterator[tuple[tuple[str | int, ...], str]]:
    """(path, message) of every non-finite number and repeated key in a parsed document.

    Iterative: a document may nest deeply (JSON up to the parser's recursion limit).
    """
    stack = [(value, path)]
    while stack:
        item, where = stack.pop()
        kind = type(item)
        if kind is float:
            if not math.isfinite(item):
                yield where, _FINITE
        elif isinstance(item, dict):
            if isinstance(item, DuplicateKeys):
                for key in dict.fromkeys(item.duplicates):
                    yield (*where, key), f"duplicate key {quote(key)}"
            stack.extend((v, (*where, str(k))) for k, v in reversed(item.items()))
        elif kind is list:
            stack.extend((v, (*where, i)) for i, v in reversed(list(enumerate(item))))


_FINITE = "must be a finite number"
_QUOTE = reprlib.Repr()
_QUOTE.maxstring = _QUOTE.maxother = 40
_QUOTE.maxlist, _QUOTE.maxdict, _QUOTE.maxlevel = 6, 4, 2


def _short(path: str | os.PathLike[str]) -> str:
    """A path as a message shows it: whole up to 80 characters, else its two ends."""
    text = os.fspath(path)
    return text if len(text) <= 80 else f"{text[:38]}...{text[-39:]}"


def quote(value: Any) -> str:
    """``repr(value)``, cut to a few dozen characters (a message never quotes 100 kB)."""
    text = _QUOTE.repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _natural(field: str) -> list[str | int]:
    """Sort key putting ``policies[2]`` before ``policies[10]``."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", field)]


class _Schema:
    """A bundled schema ready to check documents: a fast predicate of validity, jsonschema for
    the messages, and the same pair for the items of each top-level list (a policy file's
    10^5 policies go through jsonschema one by one, and only those the predicate does not
    accept). jsonschema is imported only for a document the predicate does not accept."""

    def __init__(self, name: str) -> None:
        self.root = schema(name)
        self.accepts = compile_predicate(self.root)
        self.bulk: dict[str, Predicate] = {}
        self.shape = copy.deepcopy(self.root)
        self.shape["$id"] = self.root["$id"].replace(".schema.json", ".shape.schema.json")
        for key, sub in self.root.get("properties", {}).items():
            if sub.get("type") == "array" and isinstance(sub.get("items"), dict):
                self.bulk[key] = compile_predicate(sub["items"], self.root)
                del self.shape["properties"][key]["items"]

    @cached_property
    def validators(self) -> tuple[Any, Any, dict[str, Any]]:
        """jsonschema validators of the whole schema, of its shape (the top-level lists'
        items left out) and of each such list's items."""
        import jsonschema

        def make(document: dict[str, Any]) -> jsonschema.Draft202012Validator:
            return jsonschema.Draft202012Validator(document, registry=_registry())

        whole = make(self.root)
        # The items' subschema evaluated in the root's resolver: its #/$defs refs resolve there.
        items = {k: whole.evolve(schema=self.root["properties"][k]["items"]) for k in self.bulk}
        return whole, make(self.shape), items

    def findings(self, document: Any) -> Iterator[tuple[tuple[str | int, ...], Any]]:
        """(path, scan message) and (path prefix, jsonschema error) of all not accepted."""
        whole, shape, items_validator = self.validators
        if type(document) is not dict:
            yield from _scan(document)
            yield from (((), e) for e in whole.iter_errors(document))
            return
        bulk = {k: document[k] for k in self.bulk if type(document.get(k)) is list}
        yield from _scan({k: ([] if k in bulk else v) for k, v in document.items()})
        yield from (((), e) for e in shape.iter_errors(document))
        for key, items in bulk.items():
            accepts, validator = self.bulk[key], items_validator[key]
            for index, item in enumerate(items):
                if not accepts(item):
                    yield from _scan(item, (key, index))
                    yield from (((key, index), e) for e in validator.iter_errors(item))


@cache
def _checker(name: str) -> _Schema:
    return _Schema(name)


def _numeric(error: jsonschema.ValidationError) -> bool:
    """Whether a type error is about a number where a number belongs (then the non-finite
    number's own line says it all)."""
    value = error.validator_value
    return bool({"number", "integer"} & set(value if isinstance(value, list) else [value]))


def validate(document: Any, schema_name: str, source: str) -> list[Problem]:
    """Every violation of ``schemas/<schema_name>.schema.json``, every non-finite number and
    every repeated key, one problem each.

    A field of the wrong type gets that one line (not also the checks that its type cannot
    pass), and a non-finite number only ``must be a finite number``.
    """
    checker = _checker(schema_name)
    if checker.accepts(document):
        return []
    scanned: dict[str, str] = {}
    errors: list[tuple[tuple[str | int, ...], jsonschema.ValidationError]] = []
    for prefix, finding in checker.findings(document):
        if isinstance(finding, str):
            scanned.setdefault(field_path(prefix), finding)
        else:
            errors.append((prefix, finding))
    mistyped = {field_path((*p, *e.absolute_path)): e for p, e in errors if e.validator == "type"}
    problems: dict[tuple[str, str], Problem] = {}
    for field, message in scanned.items():
        wrong = mistyped.get(field)
        if message != _FINITE or wrong is None or _numeric(wrong):
            problems[(field, message)] = Problem(source, field, message)
    for prefix, error in errors:
        field = field_path((*prefix, *error.absolute_path))
        if scanned.get(field) == _FINITE and (error.validator != "type" or _numeric(error)):
            continue
        if field in mistyped and mistyped[field] is not error:
            continue
        for path, message in _describe_all(error):
            where = field_path((*prefix, *path))
            problems.setdefault((where, message), Problem(source, where, message))
    return sorted(problems.values(), key=lambda p: (_natural(p.field), p.message))


def _enclosing(field: str) -> list[str]:
    """The fields around a field: ``a``, ``a.b`` and ``a.b[2]`` for ``a.b[2].c``."""
    return [field[:i] for i, char in enumerate(field) if char in ".[" and i > 0]


def blocked_by(problems: Iterable[Problem]) -> Callable[..., bool]:
    """A test of whether a field already has a problem, itself or a field around it.

    ``blocked(field)`` also counts problems inside the field (its items and keys);
    ``blocked(field, inner=False)`` does not (a list is usable even if an item is bad).
    Semantic checks skip blocked fields, so that a file with schema errors still gets every
    other check, and no check trips over a value of the wrong type.
    """
    fields = {p.field for p in problems}
    if not fields:
        return lambda field, *, inner=True: False
    # Sets, not scans: a file with 10^5 bad policies is asked about 10^5 fields.
    enclosing = {a for f in fields for a in _enclosing(f)}

    def blocked(field: str, *, inner: bool = True) -> bool:
        if "" in fields or field in fields:
            return True
        if any(a in fields for a in _enclosing(field)):
            return True
        return inner and field in enclosing

    return blocked


def duplicate_ids(ids: Iterable[tuple[str, str]], source: str, key: str = "id") -> list[Problem]:
    """A problem for each repeated id; ``ids`` gives (field of the item, id) pairs."""
    first: dict[str, str] = {}
    problems = []
    for field, item_id in ids:
        if item_id in first:
            message = f"duplicate id {quote(item_id)} (also {first[item_id]})"
            problems.append(Problem(source, f"{field}.{key}", message))
        first.setdefault(item_id, field)
    return problems


def load_document(path: str | os.PathLike[str], schema_name: str, role: str = "input file") -> Any:
    """Load a YAML file and validate it; raises :class:`InputError` listing every problem
    (``role``: as for :func:`read_text`)."""
    document = load_yaml(path, role)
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
