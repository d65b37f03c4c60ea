"""The simple block YAML that generators write is read without the C parser's events (issue 19
§1): whatever the text, that reader gives exactly the event builder's document (the same
values of the same types), or declines and leaves the text to the builder.

Texts: documents dumped by PyYAML in its styles, then mutated with YAML's significant
characters (indentation, dashes, colons, quotes, brackets, comments, anchors, tabs, line
breaks), and hand-written corners of the indentation rules.
"""

from __future__ import annotations

import math

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ballbotnav.errors import InputError
from ballbotnav.io import parsing
from ballbotnav.io.parsing import parse_yaml


def _builder(text: str):
    """The event builder's document (or its InputError's problems)."""
    builder = parsing._Builder("f.yaml")
    try:
        parsing._run(builder, text)
    except parsing._RefusedError as refused:
        return ("refused", str(refused.args[0]))
    except yaml.YAMLError:
        return ("syntax",)
    return builder.result


def _typed(value):
    """The value with each scalar's type beside it (1, 1.0 and True compare equal)."""
    if isinstance(value, dict):
        return ("dict", type(value).__name__, [(k, _typed(v)) for k, v in value.items()])
    if isinstance(value, list):
        return ("list", [_typed(v) for v in value])
    if isinstance(value, float) and math.isnan(value):
        return ("float", "nan")
    return (type(value).__name__, value)


def _check(text: str) -> bool:
    """The simple reader agrees with the builder on ``text``; whether it read it."""
    fast = parsing._parse_simple(text)
    if fast is NotImplemented:
        return False
    assert _typed(fast) == _typed(_builder(text)), text
    return True


WORDS = ["yes", "No", "on", "OFF", "null", "Null", "true", "~", "0x1F", "0o17", "010", "1_000",
         "1e5", "1E-3", ".inf", "-.Inf", ".nan", "+1", "-0", "0.50", "1:30", "1.", ".5", "-",
         "a b", "R12", "flow", "stop", "x#y", "a:b", "it's", 'say "hi"', "", " x", "é"]  # fmt: skip
scalars = st.one_of(
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=False, allow_infinity=True),
    st.booleans(),
    st.none(),
    st.sampled_from(WORDS),
    st.text(alphabet="abcXYZ_019.-+ ", min_size=1, max_size=6),
)
keys = st.one_of(st.sampled_from(["id", "goal", "type", "yes", "null", "1", "a b", "-x"]),
                 st.text(alphabet="abz_09", min_size=1, max_size=4))  # fmt: skip
documents = st.dictionaries(
    keys,
    st.recursive(
        scalars,
        lambda inner: st.lists(inner, max_size=4) | st.dictionaries(keys, inner, max_size=4),
        max_leaves=12,
    ),
    min_size=1,
    max_size=5,
)
MUTATIONS = [" ", "  ", "- ", "-", ":", ": ", "#", " #", "\n", "\n  ", "'", '"', "[", "]", ", ",
             "{", "}", "&a ", "*a", "!", "|", ">", "\t", "?", "%", "@", "\r", "\x85", "\u2028",
             "---\n", "...\n", "<<: ", "0", "x", "\ufeff"]  # fmt: skip


def _dump(document, style: int) -> str:
    flow = [False, None][style % 2]
    return yaml.dump(document, sort_keys=style // 2 % 2 == 1, default_flow_style=flow,
                     indent=[2, 4][style // 4 % 2], width=10**6, allow_unicode=True)  # fmt: skip


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(document=documents, style=st.integers(0, 7))
def test_dumped_documents_read_as_the_builder_reads_them(document, style) -> None:
    _check(_dump(document, style))


# Documents of the subset (plain keys, simple scalars): most of them, and many of their
# mutations, are read by the simple reader, so the two readers meet often.
simple_keys = st.sampled_from(["id", "goal", "type", "heading", "a", "b_2", "yes", "null", "x"])
simple_scalars = st.one_of(
    st.integers(-1000, 10**6),
    st.floats(-1e6, 1e6, allow_nan=False).map(lambda v: round(v, 3)),
    st.sampled_from(["flow", "stop", "R1", "yes", "No", "null", "010", "1e5", "-.5", "+1"]),
)
simple_documents = st.dictionaries(
    simple_keys,
    st.recursive(
        simple_scalars,
        lambda inner: st.lists(inner, max_size=3) | st.dictionaries(simple_keys, inner, max_size=3),
        max_leaves=10,
    ),
    min_size=1,
    max_size=4,
)


def _mutate_lines(text: str, edits) -> str:
    """Line edits that often stay in the subset: indent or dedent, add or drop a dash, drop
    a value, duplicate, move or comment a line, join two."""
    lines = text.split("\n")
    for where, how in edits:
        k = int(where * (len(lines) - 1))
        line = lines[k]
        if how == 0:
            lines[k] = "  " + line
        elif how == 1:
            lines[k] = line[2:] if line.startswith("  ") else line[1:]
        elif how == 2:
            lines[k] = "- " + line.lstrip() if "- " not in line else line.replace("- ", "", 1)
        elif how == 3:
            lines[k] = line.split(":")[0] + ":" if ":" in line else line + ":"
        elif how == 4:
            lines.insert(k, line)
        elif how == 5:
            lines.insert(0, lines.pop(k))
        elif how == 6:
            lines[k] = line + "  # c" if k % 2 else "#" + line
        elif how == 7 and k + 1 < len(lines):
            lines[k : k + 2] = [lines[k] + " " + lines[k + 1].lstrip()]
    return "\n".join(lines)


@settings(max_examples=700, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    document=st.one_of(documents, simple_documents, simple_documents),
    style=st.integers(0, 7),
    edits=st.lists(
        st.tuples(st.floats(0, 1), st.sampled_from(MUTATIONS), st.integers(0, 3)), max_size=2
    ),
    line_edits=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 7)), max_size=3),
)
def test_mutated_texts_read_as_the_builder_reads_them_or_are_left_to_it(
    document, style, edits, line_edits
) -> None:
    text = _mutate_lines(_dump(document, style), line_edits)
    for where, insert, cut in edits:
        at = int(where * len(text))
        text = text[:at] + insert + text[at + cut :]
    _check(text)
    try:
        got = parse_yaml(text, "f.yaml")
    except InputError:
        assert isinstance(_builder(text), tuple)
    else:
        assert _typed(got) == _typed(_builder(text))


# Plain keys and values of the subset, as PyYAML dumps them: read by the simple reader.
TAKEN = [
    "a: 1\n",
    "a:\n",
    "a:\nb: 2\n",
    "policies:\n- id: R0\n  goal: [1.5, -2]\n  heading: 0\n- id: R1\n  goal:\n  - 3\n  - 4\n",
    "a:\n  b:\n    c: [x, 'y z', \"q\"]\n  d: []\ne: 1\n",
    "a:\n- - 1\n" if False else "a:\n  - b: 1\n    c:\n    - 2\n  - 3\n",
    "# head\n\na: 1   # note\n  # indented comment\nb: [ 1 , 2 ]\n",
    "a:\n- x\nb:\n",
    "a:\n  b:\n",
    "a: yes\nb: No\nc: null\nd: 010\ne: 0x1F\nf: 1e5\ng: .inf\nh: -.5\ni: +1\nj: 1_000\n",
    "a:   1\nb: -0\nc: 12345678901234567890\nd: '10'\ne: ''\n",
    "-x: 1\n" if False else "x_1: 1\n_y: 2\n",
]
# Corners the simple reader leaves to the builder (errors among them).
DECLINED = [
    "a: 1\n  b: 2\n",  # more indented after a value: an error
    "a: foo\n  bar\n",  # a multi-line plain scalar
    "a:\n  b: 1\n c: 2\n",  # an indentation that matches no mapping
    "a: 1\n- 2\n",  # a dash among a mapping's keys
    "a:\n  - 1\n  b: 2\n",  # a key at a non-compact sequence's column
    "a: 1\na: 2\n",  # a repeated key
    "a: &x 1\nb: *x\n",  # anchors
    "a: !!str 1\n",  # a tag
    "a: |\n  text\n",  # a block scalar
    "a: [1,\n  2]\n",  # a flow list over two lines
    "a: {b: 1}\n",  # a flow mapping
    "a: [1, 2,]\n",  # a trailing comma
    "  a: 1\n",  # an indented top mapping
    "- 1\n",  # a top-level list
    "a: 1\n---\nb: 2\n",  # two documents
    "a:\t1\n",  # a tab
    "a: 1\r\n",  # CRLF
    "a: x\x85b: 1\n",  # NEL, a YAML 1.1 line break
    "a: 'it''s'\n",  # an escaped quote
    'a: "\\t"\n',  # an escape
    "a: -\n",  # a dash alone
    "a: b: c\n",  # a mapping value in a plain scalar
    "# only a comment\n",
    "",
    "\ufeffa: 1\n",
    "<<: {a: 1}\n",
    "a:\n" + "".join(" " * (2 * k) + f"k{k}:\n" for k in range(1, 40)),  # deeper than 32
]


@pytest.mark.parametrize("text", TAKEN)
def test_the_subset_is_read_without_events(text: str) -> None:
    assert _check(text), text


@pytest.mark.parametrize("text", DECLINED)
def test_corners_are_left_to_the_builder(text: str) -> None:
    assert parsing._parse_simple(text) is NotImplemented
    try:
        got = parse_yaml(text, "f.yaml")
    except InputError:
        assert isinstance(_builder(text), tuple)
    else:
        assert _typed(got) == _typed(_builder(text))


def test_a_generated_policy_file_is_read_without_events(tmp_path) -> None:
    policies = [
        {"id": f"R{k}", "type": "stop" if k % 7 else "flow", "goal": [k * 0.5, -k], "heading": k}
        for k in range(500)
    ]
    document = {"defaults": {"ellipsoid": [0.6, 0.5, 0.6, 0.45], "cone_length": 1.0},
                "policies": policies}  # fmt: skip
    for flow in (False, None):
        text = yaml.dump(
            document, Dumper=yaml.CSafeDumper, sort_keys=False, default_flow_style=flow
        )
        assert _check(text)
        assert parse_yaml(text, "p.yaml") == document
