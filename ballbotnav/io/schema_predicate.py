"""A JSON Schema compiled into a fast yes/no test: is this document certainly valid?

Validating a 10^5-policy file with ``jsonschema`` walks 10^5 mappings keyword by keyword and
takes seconds; most files are valid. :func:`compile_predicate` turns a schema into nested
closures that answer "valid" about ten times faster, and :func:`~ballbotnav.io.files.validate`
asks ``jsonschema`` for its messages only about the parts the predicate does not accept.

The predicate is conservative: it accepts only what the schema accepts, holding only finite
numbers and plain ``dict`` mappings (not a :class:`~ballbotnav.io.parsing.DuplicateKeys`), and
it rejects what it cannot judge (an unknown keyword, a float where an integer belongs). A
rejection therefore means "ask jsonschema", never "invalid".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

__all__ = ["Predicate", "compile_predicate"]

Predicate = Callable[[Any], bool]

# Keywords that do not constrain the instance.
_ANNOTATIONS = {"$schema", "$id", "$defs", "title", "description", "default", "examples"}


def _never(value: Any) -> bool:
    return False


def _finite_number(value: Any) -> bool:
    kind = type(value)
    return kind is int or (kind is float and math.isfinite(value))


def _clean(value: Any) -> bool:
    """No non-finite number, repeated key or non-JSON value anywhere inside."""
    stack = [value]
    while stack:
        item = stack.pop()
        kind = type(item)
        if kind is float:
            if not math.isfinite(item):
                return False
        elif kind is dict:
            stack.extend(item.values())
        elif kind is list:
            stack.extend(item)
        elif kind not in (str, int, bool, type(None)):
            return False
    return True


_TYPES: dict[str, Predicate] = {
    "number": _finite_number,
    "integer": lambda v: type(v) is int,
    "string": lambda v: type(v) is str,
    "boolean": lambda v: type(v) is bool,
    "null": lambda v: v is None,
    "object": lambda v: type(v) is dict,
    "array": lambda v: type(v) is list,
}


def _type_test(spec: str | list[str]) -> Predicate:
    kinds = [spec] if isinstance(spec, str) else list(spec)
    if any(k not in _TYPES for k in kinds):
        return _never
    tests = [_TYPES[k] for k in kinds]
    if len(tests) == 1:
        return tests[0]
    return lambda v: any(t(v) for t in tests)


class _Compiler:
    def __init__(self, root: dict[str, Any]) -> None:
        self.root = root
        self.refs: dict[str, Predicate] = {}

    def ref(self, pointer: str) -> Predicate:
        if not pointer.startswith("#/"):
            return _never
        if pointer not in self.refs:
            target: Any = self.root
            for part in pointer[2:].split("/"):
                if not isinstance(target, dict) or part not in target:
                    return _never
                target = target[part]
            self.refs[pointer] = _never  # a recursive schema: not compiled (conservative)
            self.refs[pointer] = self.compile(target)
        return self.refs[pointer]

    def compile(self, schema: Any) -> Predicate:
        """The predicate of one schema: one closure for its type, then the other keywords."""
        if schema is True or schema == {}:
            return _clean
        if not isinstance(schema, dict):
            return _never
        for key in schema:
            if key not in _KEYWORDS and key not in _ANNOTATIONS and not key.startswith("x-"):
                return _never
        kind = schema.get("type")
        typed = {"array": self.array, "object": self.object, "number": _number, "integer": _number}
        tests: list[Predicate] = []
        if isinstance(kind, str) and kind in typed:
            tests.append(typed[kind](schema, integer=kind == "integer"))
        else:
            if kind is not None:
                tests.append(_type_test(kind))
            if any(k in schema for k in _ARRAY | _OBJECT | _NUMBER):
                return _never  # keywords for a type the schema does not fix: not judged here
        if "$ref" in schema:
            tests.append(self.ref(schema["$ref"]))
        if "enum" in schema:
            options = frozenset(schema["enum"])
            if not all(type(o) is str for o in options):
                return _never  # 1 == True: only string enums are judged here
            tests.append(lambda v: type(v) is str and v in options)
        if "minLength" in schema:
            n = schema["minLength"]
            tests.append(lambda v: type(v) is not str or len(v) >= n)
        if "oneOf" in schema:
            # Exactly one must hold: only exact options ("required" alone) may be judged, as a
            # conservative "no" about one option could turn two into one.
            if not all(isinstance(s, dict) and set(s) == {"required"} for s in schema["oneOf"]):
                return _never
            options_required = [tuple(s["required"]) for s in schema["oneOf"]]
            tests.append(
                lambda v: (
                    sum(all(k in v for k in r) for r in options_required) == 1
                    if type(v) is dict
                    else False
                )
            )
        return _all(tests)

    def array(self, schema: dict[str, Any], integer: bool = False) -> Predicate:
        lo, hi = schema.get("minItems", 0), schema.get("maxItems", math.inf)
        item = self.compile(schema["items"]) if "items" in schema else _clean

        def test(v: Any) -> bool:
            if type(v) is not list or not lo <= len(v) <= hi:
                return False
            for x in v:  # noqa: SIM110 - a loop: twice as fast as all() on a generator
                if not item(x):
                    return False
            return True

        return test

    def object(self, schema: dict[str, Any], integer: bool = False) -> Predicate:
        required = tuple(schema.get("required", ()))
        properties = {k: self.compile(s) for k, s in schema.get("properties", {}).items()}
        extra = schema.get("additionalProperties", True)
        if extra is not False and extra is not True:
            return _never
        closed = extra is False

        def test(v: Any) -> bool:
            if type(v) is not dict:
                return False
            for key in required:
                if key not in v:
                    return False
            for key, item in v.items():
                check = properties.get(key)
                if check is None:
                    if closed or not _clean(item):
                        return False
                elif not check(item):
                    return False
            return True

        return test


def _number(schema: dict[str, Any], integer: bool = False) -> Predicate:
    """A finite number (an int for ``integer``) within the schema's bounds."""
    lo = max(schema.get("minimum", -math.inf), -math.inf)
    lo_open = schema.get("exclusiveMinimum", -math.inf)
    hi = schema.get("maximum", math.inf)
    hi_open = schema.get("exclusiveMaximum", math.inf)

    def test(v: Any) -> bool:
        kind = type(v)
        if kind is float:
            if integer or v - v != 0.0:  # inf - inf and nan - nan are nan
                return False
        elif kind is not int:
            return False
        return lo <= v <= hi and lo_open < v < hi_open

    return test


def _all(tests: list[Predicate]) -> Predicate:
    if not tests:
        return _clean
    if len(tests) == 1:
        return tests[0]

    def test(v: Any) -> bool:
        for check in tests:  # noqa: SIM110 - a loop: twice as fast as all() on a generator
            if not check(v):
                return False
        return True

    return test


_ARRAY = {"items", "minItems", "maxItems"}
_OBJECT = {"properties", "required", "additionalProperties"}
_NUMBER = {"minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"}
_KEYWORDS = {
    "$ref",
    "type",
    "enum",
    "minimum",
    "exclusiveMinimum",
    "maximum",
    "exclusiveMaximum",
    "minLength",
    "minItems",
    "maxItems",
    "items",
    "required",
    "properties",
    "additionalProperties",
    "oneOf",
}


def compile_predicate(schema: dict[str, Any], root: dict[str, Any] | None = None) -> Predicate:
    """A test that returns True only for documents that ``schema`` accepts and that hold no
    non-finite number and no repeated key (``root``: the document its ``#/...`` refs point in).
    """
    return _Compiler(schema if root is None else root).compile(schema)
