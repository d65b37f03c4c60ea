"""Where computed results are kept between runs: the protocol the planner's screening and the
Monte Carlo checks read and write through (:class:`ballbotnav.io.cache.ResultCache` is the
one the command line gives them). It lives in the lowest layer that keeps results, so that
every layer above names the same protocol."""

from __future__ import annotations

from typing import Any, Protocol

__all__ = ["ResultStore"]


class ResultStore(Protocol):
    """``key(kind, fields)`` names a result by everything that decides it, ``get`` returns
    what is stored under a key (None if nothing trustworthy is), ``put`` stores a JSON-able
    result."""

    def key(self, kind: str, fields: Any) -> str: ...

    def get(self, key: str) -> Any | None: ...

    def put(self, key: str, result: Any) -> None: ...
