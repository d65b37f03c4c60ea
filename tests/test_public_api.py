"""The package's public API (``ballbotnav/__init__.py``): what ``dir`` lists is ``__all__``,
and every name resolves to the object of the module it lives in."""

from __future__ import annotations

import importlib

import ballbotnav


def test_dir_lists_the_public_api_and_nothing_of_the_module_s_own_imports():
    assert dir(ballbotnav) == sorted(ballbotnav.__all__)
    assert not {"Any", "TYPE_CHECKING", "annotations", "importlib"} & set(dir(ballbotnav))


def test_every_public_name_is_its_module_s_object():
    for name in ballbotnav.__all__:
        if name == "__version__":
            continue
        module = importlib.import_module(ballbotnav._PUBLIC[name])
        assert getattr(ballbotnav, name) is getattr(module, name), name
