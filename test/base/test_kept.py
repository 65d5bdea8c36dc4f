"""The bounded stores and override-value keys of :mod:`carbody_monitor.kept`."""

from __future__ import annotations

from carbody_monitor import kept


def test_a_store_keeps_at_most_kept_entries_dropping_the_oldest_first():
    store: dict[int, int] = {}
    for i in range(kept.KEPT + 5):
        assert kept.keep(store, i, i * i) == i * i
    assert len(store) == kept.KEPT
    assert min(store) == 5 and store[kept.KEPT + 4] == (kept.KEPT + 4) ** 2


def test_values_key_is_the_same_in_any_order_and_tells_types_apart():
    assert kept.values_key({"a": 1, "b": 2.0}) == kept.values_key({"b": 2.0, "a": 1})
    assert kept.values_key({"a": 1}) != kept.values_key({"a": 1.0})
    assert kept.values_key({"a": True}) != kept.values_key({"a": 1})
    assert kept.values_key({"a": [1, 2]}) != kept.values_key({"a": (1, 2)})


def test_values_key_is_none_for_a_value_it_cannot_key_exactly():
    assert kept.values_key({"a": {"x": 1}}) is None
    assert kept.values_key({"a": [1, object()]}) is None


def test_built_once_builds_again_when_the_file_changes(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text("a: 1\n")
    calls: list[int] = []

    def make() -> int:
        calls.append(1)
        return len(calls)

    assert kept.built_once(("t",), p, make) == 1
    assert kept.built_once(("t",), p, make) == 1
    p.write_text("a: 22\n")  # another size: another version
    assert kept.built_once(("t",), p, make) == 2
    assert kept.built_once(None, p, make) == 3
