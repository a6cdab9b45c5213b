"""The public API: every exported name resolves, the list is sorted."""

import stickslip


def test_all_names_resolve():
    for name in stickslip.__all__:
        assert getattr(stickslip, name) is not None


def test_all_is_sorted():
    assert stickslip.__all__ == sorted(stickslip.__all__)


def test_version():
    assert stickslip.__version__.count(".") == 2
