"""Hostile-input-safe parsing of YAML and JSON text into plain documents.

Every input file may be written by an attacker, so the parsers here refuse, quickly and with a
:class:`~ballbotnav.errors.Problem` naming the field, what would otherwise hang, crash or
mislead:

- nesting deeper than :data:`MAX_DEPTH` levels (PyYAML's C composer overflows the C stack on
  ``[[[...]]]`` 10^5 deep, and ``json`` raises ``RecursionError``);
- recursive aliases (``&a [*a]``) and aliases that expand past :data:`MAX_ALIAS_NODES` nodes
  ("billion laughs"): the expansion is counted from each anchor's size, never walked;
- duplicate mapping keys (YAML and JSON forbid them; both parsers would keep the last one):
  the mapping keeps the first and is marked (:class:`DuplicateKeys`) so that validation reports
  ``duplicate key 'id'`` at the key's field;
- integers too large for a float (and past Python's ``int`` digit limit) become infinite
  floats, which validation reports as ``must be a finite number``.

YAML is read from the C parser's event stream by an iterative builder (no recursion, no
PyYAML node graph: composing nodes costs 5-9 s for a 10^5-policy file, the events 1.3 s).
Plain scalars resolve as PyYAML's safe loader resolves them (YAML 1.1), plus ``1e9`` as a
float (YAML 1.2 and JSON); dates stay strings, and mapping keys are always the key's text.

The events themselves cost most of that (1.5-2 s for 10^5 policies: three Python objects
each), so the block YAML that generators write (PyYAML's dump, block style with or without
flow lists) is read line by line instead (:func:`_parse_simple`): a strict subset, checked
against the C parser's own count of the events (its ``raw_parse``, which builds none), that
gives the builder's document or leaves the text to it.
"""

from __future__ import annotations

import gc
import json
import math
import re
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import ScalarNode

from ballbotnav.errors import InputError, Problem, field_path

__all__ = [
    "MAX_ALIAS_NODES",
    "MAX_DEPTH",
    "DuplicateKeys",
    "collector_paused",
    "parse_json",
    "parse_yaml",
]

MAX_DEPTH = 32
"""Deepest nesting accepted (the file formats need at most 5 levels)."""

MAX_ALIAS_NODES = 1_000_000
"""Most nodes that aliases may add to a YAML document (beyond ten times its own size)."""

_LONGEST_NUMBER = 1000  # characters: any integer literal longer than this is past a float


@contextmanager
def collector_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while a document (or what is made from it) is
    built: 10^5 mappings, lists or records set off collections that rescan every object
    alive (the document among them) and find nothing, since none of them forms a cycle."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


class DuplicateKeys(dict):
    """A mapping in which some keys were given more than once (the first value is kept)."""

    duplicates: list[str]


class _Resolver(yaml.resolver.Resolver):
    """PyYAML's implicit scalar types, plus ``1e9`` (no dot) as a float."""


_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9]+[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)
_IMPLICIT = _Resolver.yaml_implicit_resolvers
_CONSTRUCTOR = SafeConstructor()
_TAG = "tag:yaml.org,2002:"
_MERGE = object()  # the value of a plain ``<<`` key
_SIMPLE_NUMBER = re.compile(r"-?(?:0|[1-9][0-9]{0,17})(\.[0-9]+)?\Z")
_COLLECTION_TAGS = (None, "!", _TAG + "map", _TAG + "seq")


def _finite_int(value: int) -> int | float:
    """An integer, or an infinity when no float can hold it."""
    if -1.7976931348623157e308 <= value <= 1.7976931348623157e308:
        return value
    return math.inf if value > 0 else -math.inf


def _yaml_int(text: str) -> int | float:
    if text.isdigit() and (text[0] != "0" or text == "0") and len(text) < 300:
        return int(text)  # the common case (YAML 1.1 reads 012 as octal: not here)
    if len(text) > _LONGEST_NUMBER:
        return -math.inf if text.startswith("-") else math.inf
    try:
        return _finite_int(_CONSTRUCTOR.construct_yaml_int(ScalarNode(_TAG + "int", text)))
    except ValueError:  # past sys.get_int_max_str_digits(): not a finite float either
        return -math.inf if text.startswith("-") else math.inf


def _yaml_float(text: str) -> float:
    try:
        return float(text)  # the common case; YAML's own forms (.inf, 1:30.5) below
    except ValueError:
        pass
    return float(_CONSTRUCTOR.construct_yaml_float(ScalarNode(_TAG + "float", text)))


def _yaml_bool(text: str) -> bool:
    return bool(_CONSTRUCTOR.construct_yaml_bool(ScalarNode(_TAG + "bool", text)))


_SCALARS = {
    _TAG + "null": lambda text: None,
    _TAG + "bool": _yaml_bool,
    _TAG + "int": _yaml_int,
    _TAG + "float": _yaml_float,
    _TAG + "str": str,
    _TAG + "timestamp": str,
    _TAG + "value": str,
    _TAG + "merge": lambda text: _MERGE,
}


def _plain(text: str) -> Any:
    """The value of a plain (unquoted, untagged) scalar."""
    simple = _SIMPLE_NUMBER.match(text)
    if simple:  # the bulk of a generated file, read as the YAML 1.1 rules below read it
        return float(text) if simple.group(1) else int(text)
    for tag, regexp in _IMPLICIT.get(text[:1], []) if text else _IMPLICIT.get("", []):
        if regexp.match(text):
            return _SCALARS[tag](text)
    return text


class _RefusedError(Exception):
    """Stop building: the document cannot be read (the problem is in ``args[0]``)."""


class _Builder:
    """Builds a document from the YAML parser's events, iteratively, with the limits above."""

    def __init__(self, source: str) -> None:
        self.source = source
        # Each frame: [container, is_mapping, pending key (or None), anchor, first node, merges]
        self.stack: list[list[Any]] = []
        self.anchors: dict[str, tuple[Any, int]] = {}
        self.open_anchors: set[str] = set()
        self.nodes = 0  # nodes read, aliases counted at their expanded size
        self.alias_nodes = 0
        self.result: Any = None
        self.documents = 0

    def refuse(self, message: str, key: Any = None) -> _RefusedError:
        field = self.field(key)
        return _RefusedError(Problem(self.source, field, message))

    def field(self, key: Any = None) -> str:
        """The field path of the node being read (``key``: a key being read in the top map)."""
        parts: list[str | int] = []
        for frame in self.stack:
            if frame[1]:
                if frame[2] is not None and frame[2] is not _MERGE:
                    parts.append(frame[2])
            else:
                parts.append(len(frame[0]))
        if key is not None:
            parts.append(key)
        return field_path(parts)

    def add(self, value: Any) -> None:
        """Put a finished value into the container being read (or make it the document)."""
        if not self.stack:
            self.result = value
            return
        frame = self.stack[-1]
        if not frame[1]:
            frame[0].append(value)
            return
        key = frame[2]
        if key is None:
            raise self.refuse("a mapping key must be a plain value (a scalar), not a collection")
        if key is _MERGE:
            self.merge(frame, value)
        elif type(key) is not _Discard:
            frame[0][key] = value
        frame[2] = None

    def key(self, frame: list[Any], text: str, value: Any) -> None:
        """Read a mapping key; a repeated one is recorded (the first value is kept)."""
        if value is _MERGE:
            frame[2] = _MERGE
            return
        mapping = frame[0]
        if text in mapping:
            if type(mapping) is not DuplicateKeys:
                mapping = frame[0] = DuplicateKeys(mapping)
                mapping.duplicates = []
            mapping.duplicates.append(text)
            frame[2] = _Discard(text)
            return
        frame[2] = text

    def merge(self, frame: list[Any], value: Any) -> None:
        """``<<: *base`` or ``<<: [*a, *b]`` (YAML merge keys, as PyYAML reads them)."""
        merges = value if isinstance(value, list) else [value]
        if not all(isinstance(m, dict) for m in merges):
            raise self.refuse("<< (merge) needs a mapping or a list of mappings", "<<")
        if frame[5] is None:
            frame[5] = []
        frame[5].extend(merges)

    def start(self, container: Any, is_mapping: bool, anchor: str | None) -> None:
        if self.stack and self.stack[-1][1] and self.stack[-1][2] is None:
            raise self.refuse("a mapping key must be a plain value (a scalar), not a collection")
        if len(self.stack) >= MAX_DEPTH:
            raise self.refuse(f"nested deeper than {MAX_DEPTH} levels")
        self.nodes += 1
        if anchor is not None:
            self.open_anchors.add(anchor)
        self.stack.append([container, is_mapping, None, anchor, self.nodes, None])

    def end(self) -> None:
        container, _, _, anchor, first, merges = self.stack.pop()
        if merges:
            for extra in merges:  # explicit keys win, then earlier merged mappings
                for k, v in extra.items():
                    container.setdefault(k, v)
        if anchor is not None:
            self.open_anchors.discard(anchor)
            self.anchors[anchor] = (container, self.nodes - first + 1)
        self.add(container)

    def alias(self, name: str) -> None:
        if name in self.open_anchors:
            raise self.refuse(f"recursive alias *{name} (it refers to itself)")
        if name not in self.anchors:
            raise self.refuse(f"undefined alias *{name}")
        value, size = self.anchors[name]
        self.nodes += size
        self.alias_nodes += size
        limit = MAX_ALIAS_NODES + 10 * (self.nodes - self.alias_nodes)
        if self.alias_nodes > limit:
            message = f"aliases expand to more than {limit} nodes (an alias bomb?)"
            raise self.refuse(message)
        self.scalar_or_alias(value, str(value) if not isinstance(value, list | dict) else None)

    def scalar_or_alias(self, value: Any, text: str | None) -> None:
        frame = self.stack[-1] if self.stack else None
        if frame is not None and frame[1] and frame[2] is None:
            if text is None:
                raise self.refuse(
                    "a mapping key must be a plain value (a scalar), not a collection"
                )
            self.key(frame, text, value)
            return
        self.add(value)

    def scalar(self, event: yaml.ScalarEvent) -> None:
        text = event.value
        tag = event.tag
        if tag is None or tag == "!":
            value = _plain(text) if event.implicit[0] and tag is None else text
        elif tag in _SCALARS and tag != _TAG + "merge":
            try:
                value = _SCALARS[tag](text)
            except (ValueError, TypeError, KeyError):
                raise self.refuse(f"not a valid {tag.rsplit(':', 1)[-1]}: {text[:40]!r}") from None
        else:
            raise self.refuse(f"unsupported YAML tag {tag[:40]}")
        self.nodes += 1
        if event.anchor is not None:
            self.anchors[event.anchor] = (value, 1)
        self.scalar_or_alias(value, text)


class _Discard(str):
    """The pending key of a repeated mapping key: its value is read and dropped."""


def _run(builder: _Builder, text: str) -> None:
    """Feed the C parser's events to the builder.

    The hot loop: plain keys and plain values in a mapping or a list, the bulk of a file, are
    handled inline; everything else (anchors, tags, merges, repeats, limits) in the builder.
    """
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)(text)
    get_event = loader.get_event
    scalar_event, alias_event = yaml.ScalarEvent, yaml.AliasEvent
    mapping_start, sequence_start = yaml.MappingStartEvent, yaml.SequenceStartEvent
    ends = (yaml.MappingEndEvent, yaml.SequenceEndEvent)
    stack = builder.stack
    try:
        while True:
            event = get_event()
            kind = type(event)
            if kind is scalar_event:
                if stack and event.anchor is None and event.tag is None:
                    frame = stack[-1]
                    container, pending = frame[0], frame[2]
                    text = event.value
                    if frame[1] and pending is None:
                        if text not in container and text != "<<":
                            frame[2] = text
                            continue
                    elif pending is None or type(pending) is str:
                        if not event.implicit[0]:
                            value = text
                        elif text[:1] in _IMPLICIT:
                            value = _plain(text)
                        else:
                            value = text
                        if value is not _MERGE:
                            if pending is None:
                                container.append(value)
                            else:
                                container[pending] = value
                                frame[2] = None
                            builder.nodes += 1
                            continue
                builder.scalar(event)
            elif kind in ends:
                builder.end()
            elif kind is mapping_start or kind is sequence_start:
                if event.tag not in _COLLECTION_TAGS:
                    raise builder.refuse(f"unsupported YAML tag {event.tag[:40]}")
                is_mapping = kind is mapping_start
                builder.start({} if is_mapping else [], is_mapping, event.anchor)
            elif kind is alias_event:
                builder.alias(event.anchor)
            elif kind is yaml.DocumentStartEvent:
                builder.documents += 1
                if builder.documents > 1:
                    problem = Problem(builder.source, "", "more than one YAML document (---)")
                    raise _RefusedError(problem)
            elif kind is yaml.StreamEndEvent or event is None:
                return
    finally:
        loader.dispose()


# -- the simple block YAML of generated files ------------------------------------------------

_SCALAR = (
    r"(?:[A-Za-z0-9_.+]|-(?=[0-9.]))[A-Za-z0-9_.+-]*"  # plain: no space, indicator or quote
    r"|'[ -&(-~]*'"  # single-quoted, no quote inside (so no escape)
    r'|"[ !#-\[\]-~]*"'  # double-quoted, no quote or backslash inside
)
_FLOW = rf"\[ *(?:(?:{_SCALAR})(?: *, *(?:{_SCALAR}))*)? *\]"
_SIMPLE_LINE = re.compile(
    rf"(?P<indent> *)(?P<dash>- +)?"
    rf"(?:(?P<key>[A-Za-z_][A-Za-z0-9_]*):(?: +(?P<value>{_SCALAR}|{_FLOW}))?"
    rf"|(?P<item>{_SCALAR}|{_FLOW}))"
    r"(?: +#[ -~]*)? *"
)
_FLOW_ITEM = re.compile(_SCALAR)
_BLANK = re.compile(r" *(?:#[ -~]*)?")
_SIMPLE_START = tuple("#abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_\n")
"""How a text in the simple subset begins (a key, a comment or a blank line)."""


class _NotSimpleError(Exception):
    """The text is not in the simple subset: the event builder reads it."""


def _simple_scalar(text: str) -> Any:
    first = text[0]
    if first == "'" or first == '"':
        return text[1:-1]
    if first not in _IMPLICIT:
        return text  # no implicit type starts so: a string
    simple = _SIMPLE_NUMBER.match(text)
    if simple:
        return float(text) if simple.group(1) else int(text)
    return _plain(text)


def _parse_simple(text: str) -> Any:
    """The document of a text in the block YAML that generators write, or ``NotImplemented``.

    The subset: a block mapping at the top, block mappings and sequences by indentation,
    plain keys, and values that are plain scalars without spaces or indicators, quoted
    scalars without escapes, or one-line flow lists of those; full-line and trailing
    comments; printable ASCII only. Every line must match it exactly, and the result must
    have the structure the C parser finds (the same number of events, counted by its
    ``raw_parse`` without building them), else ``NotImplemented``: anything else (anchors,
    tags, merges, repeated keys, multi-line scalars, errors) is the event builder's. Values
    resolve as :func:`_plain` resolves them, keys are their text, as there.
    """
    loader = getattr(yaml, "CSafeLoader", None)
    if loader is None or not text.startswith(_SIMPLE_START):
        return NotImplemented
    try:
        with collector_paused():
            result, events = _simple_document(text)
    except _NotSimpleError:
        return NotImplemented
    parser = loader(text)
    try:
        if parser.raw_parse() != events:
            return NotImplemented
    except yaml.YAMLError:
        return NotImplemented
    finally:
        parser.dispose()
    return result


def _simple_document(text: str) -> tuple[dict[str, Any], int]:
    """The simple subset's document and its number of events (:class:`_NotSimpleError` if the
    text leaves the subset)."""
    root: dict[str, Any] = {}
    # Frames: [indent, container, is_mapping, pending key (a mapping's key awaiting a
    # nested value, or None)].
    stack: list[list[Any]] = [[0, root, True, None]]
    events = 6  # stream, document and root mapping start and end
    line_match, blank = _SIMPLE_LINE.fullmatch, _BLANK.fullmatch
    scalar, items = _simple_scalar, _FLOW_ITEM.findall
    first = True
    top = stack[-1]
    for line in text.split("\n"):
        match = line_match(line)
        if match is None:
            if blank(line):
                continue
            raise _NotSimpleError
        indent_text, dash, key, value, item = match.groups()
        indent = len(indent_text)
        if first:
            if indent or dash:
                raise _NotSimpleError  # the top is a mapping at column 0
            first = False
        # Find the container of this line, closing the ones it leaves.
        while True:
            if top[3] is not None:  # a mapping's key awaits its value
                if indent > top[0] or (indent == top[0] and dash):
                    nested: Any = [] if dash else {}
                    top[1][top[3]] = nested
                    top[3] = None
                    top = [indent, nested, not dash, None]
                    stack.append(top)
                    events += 2
                    break
                top[3] = None  # nothing nested: the value stays null
                events += 1
            if indent == top[0]:
                if top[2] is (dash is None):  # a mapping's key, or a sequence's dash
                    break
                if top[2] or len(stack) == 1:
                    raise _NotSimpleError  # a dash among a mapping's keys
                stack.pop()  # a key after a sequence at its key's column: the sequence ends
                top = stack[-1]
                continue
            if indent > top[0] or len(stack) == 1:
                raise _NotSimpleError  # deeper than anything open (a continuation line?), or wrong
            stack.pop()
            top = stack[-1]
        if dash:
            if key is None:
                if item[0] == "[":
                    entry = [scalar(t) for t in items(item)]
                    events += 2 + len(entry)
                else:
                    entry = scalar(item)
                    events += 1
                top[1].append(entry)
                continue
            mapping: dict[str, Any] = {}
            top[1].append(mapping)
            top = [indent + len(dash), mapping, True, None]
            stack.append(top)
            events += 2
        elif key is None:
            raise _NotSimpleError  # a bare scalar among a mapping's keys
        container = top[1]
        if key in container:
            raise _NotSimpleError  # a repeated key: the builder marks it
        if value is None:
            top[3] = key
            container[key] = None
            events += 1
        elif value[0] == "[":
            entry = container[key] = [scalar(t) for t in items(value)]
            events += 3 + len(entry)
        else:
            container[key] = scalar(value)
            events += 2
        if len(stack) > MAX_DEPTH:
            raise _NotSimpleError
    if first:
        raise _NotSimpleError  # nothing but comments: the builder says what that is
    for frame in stack:
        if frame[2] and frame[3] is not None:
            events += 1  # a last key without a value: null
    return root, events


def parse_yaml(text: str, source: str) -> Any:
    """The document in a YAML text.

    Raises
    ------
    InputError
        For a syntax error, or a document that breaks one of the limits above.
    """
    simple = _parse_simple(text)
    if simple is not NotImplemented:
        return simple
    builder = _Builder(source)
    try:
        _run(builder, text)
    except _RefusedError as refused:
        raise InputError([refused.args[0]]) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError.single(source, "", f"YAML syntax error{where}: {problem}") from None
    return builder.result


def _json_int(text: str) -> int | float:
    if len(text) > _LONGEST_NUMBER:
        return -math.inf if text.startswith("-") else math.inf
    try:
        return _finite_int(int(text))
    except ValueError:
        return -math.inf if text.startswith("-") else math.inf


def _json_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    mapping = dict(pairs)
    if len(mapping) == len(pairs):
        return mapping
    first: dict[str, Any] = {}
    repeated = []
    for key, value in pairs:
        if key in first:
            repeated.append(key)
        else:
            first[key] = value
    marked = DuplicateKeys(first)
    marked.duplicates = repeated
    return marked


def parse_json(text: str, source: str) -> Any:
    """The document in a JSON text, or ``NotImplemented`` when the text is not JSON.

    Raises
    ------
    InputError
        When the JSON nests too deeply for the parser.
    """
    try:
        return json.loads(text, parse_int=_json_int, object_pairs_hook=_json_object)
    except RecursionError:
        raise InputError.single(source, "", f"nested deeper than {MAX_DEPTH} levels") from None
    except ValueError:
        return NotImplemented
