"""plaid.networks: its names come from their modules on first use (so that NetConfig imports
without torch), and behave as if imported there."""

import importlib

import pytest

import plaid.networks as networks


def test_every_exported_name_is_its_modules_own():
    for name, module in networks._SOURCES.items():
        source = importlib.import_module(f"plaid.networks.{module}")
        assert getattr(networks, name) is getattr(source, name), name
    assert set(networks.__all__) <= set(dir(networks))
    # NetConfig is one class, wherever it is imported from
    from plaid.networks import NetConfig
    from plaid.networks.models import NetConfig as from_models

    assert NetConfig is from_models


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'build_critic'"):
        networks.build_critic  # noqa: B018
    with pytest.raises(ImportError):
        from plaid.networks import build_critic  # noqa: F401
