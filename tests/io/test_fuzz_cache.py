"""Cache entries fuzzed as an attacker would write them: an entry is a file in the user's cache
directory, and a checksum is no signature. Whatever an entry holds, reading it gives a result
or None (recomputed), never an exception; and a result that parses but is not what the reader
stored (the screened prepares graph, a query's link) is recomputed, not trusted.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ballbotnav.geometry.domains import DomainArrays
from ballbotnav.io.cache import ResultCache
from ballbotnav.io.files import data_path
from ballbotnav.io.policies import load_policies
from ballbotnav.placement.links import _from_result as link_from_result
from ballbotnav.planning.prepares import _from_result as screening_from_result

KEY = "ab" + "0" * 62
ARRAYS = DomainArrays.from_specs(load_policies(data_path("maps") / "paper-policies.yaml"))

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.sampled_from([10**400, -(10**400), 2**64])  # beyond any float
    | st.floats()  # NaN and infinities too: Python's JSON reader takes them
    | st.text(max_size=12),
    lambda inner: (
        st.lists(inner, max_size=6) | st.dictionaries(st.text(max_size=10), inner, max_size=6)
    ),
    max_leaves=40,
)
"""Any JSON value, small."""

_SPEC_KEYS = ["id", "kind", "goal", "heading", "speed", "ellipsoid", "cone_length",
              "outer_scale", "goal_set"]  # fmt: skip
_rows = st.lists(json_values, min_size=len(ARRAYS), max_size=len(ARRAYS) + 2)
shaped = st.fixed_dictionaries(
    {
        name: json_values | _rows
        for name in ("touches", "gap", "in_bounds", "source", "target", "candidates")
    }
) | st.fixed_dictionaries(
    {
        "specs": st.lists(st.dictionaries(st.sampled_from(_SPEC_KEYS), json_values), max_size=3),
        "station": json_values,
    }
)
"""Results with the keys the readers look for, each holding anything."""

HOSTILE_TEXT = [
    "[" * 100_000 + "]" * 100_000,  # deeper than the parser follows
    '{"key": "' + KEY + '", "result": ' + "[" * 50_000 + "]" * 50_000 + "}",
    "\xff\xfe garbage",
    '{"key": 1e999999}',
    "",
    "9" * 100_000,
]


def _entry(directory: Path) -> Path:
    path = directory / KEY[:2] / f"{KEY}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def test_hostile_text_in_an_entry_reads_as_missing(tmp_path: Path) -> None:
    cache = ResultCache(tmp_path)
    for text in HOSTILE_TEXT:
        _entry(tmp_path).write_bytes(text.encode("utf-8", "surrogatepass"))
        assert cache.get(KEY) is None


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(json_values | shaped)
def test_any_result_under_the_right_key_and_checksum_is_checked_before_use(result) -> None:
    """An entry with a valid checksum over anything at all: the readers give what they
    stored or None."""
    screening = screening_from_result(result, ARRAYS)
    if screening is not None:
        check, kept, links = screening
        assert len(check.gap) == len(ARRAYS)
        assert ((links.source >= 0) & (links.source < len(kept))).all()
    link = link_from_result(result)
    if link is not None:
        specs, station = link
        assert specs and all(len(p.ellipsoid) == 4 for p in specs)
        assert all(min(p.ellipsoid) > 0 and p.outer_scale >= 1 for p in specs)
        assert len(station) == 2


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(min_value=-(10**20), max_value=10**20), max_size=8))
def test_links_pointing_anywhere_are_refused(indices) -> None:
    """A stored screening whose links point outside the kept rows is recomputed."""
    n = len(ARRAYS)
    good = {
        "touches": [[] for _ in range(n)],
        "gap": [(1.0).hex()] * n,
        "in_bounds": [True] * n,
        "source": [0] * len(indices),
        "target": indices,
        "candidates": 0,
    }
    found = screening_from_result(json.loads(json.dumps(good)), ARRAYS)
    inside = all(0 <= k < n for k in indices)
    assert (found is not None) == inside
    if found is not None:
        np.testing.assert_array_equal(found[2].target, indices)
