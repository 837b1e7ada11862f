"""The public API: every name in ``__all__`` exists, and the list is sorted."""

import redundancy


def test_every_public_name_exists():
    missing = [name for name in redundancy.__all__ if not hasattr(redundancy, name)]
    assert missing == []


def test_public_names_are_sorted_and_unique():
    assert redundancy.__all__ == sorted(set(redundancy.__all__))


def test_registry_has_the_papers_laws():
    for name in ("torque_min", "accel_min", "velocity_min", "balanced_velocity", "balanced_accel"):
        assert name in redundancy.LAWS
