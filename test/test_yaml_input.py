"""YAML nested too deep is refused with the line of the first collection too deep, whichever parser reads it
(libyaml's, counted on the composed nodes, or PyYAML's own, counted on its events), aliases counted once."""

from __future__ import annotations

import pytest

from carbody_monitor import yaml_input
from carbody_monitor.errors import ConfigError

NESTED_MAPS = "x:\n" + "".join("  " * i + f"k{i}:\n" for i in range(1, 70)) + "  " * 70 + "v: 1\n"


@pytest.fixture(params=["libyaml", "pure"])
def parser(request, monkeypatch):
    if request.param == "pure":
        monkeypatch.setattr(yaml_input, "PARSER", yaml_input.Loader)
    elif yaml_input.PARSER is yaml_input.Loader:
        pytest.skip("PyYAML without libyaml here")  # not the case on either CI lane
    return request.param


@pytest.mark.parametrize(("doc", "line"), [(NESTED_MAPS, 65), ("a: " + "[" * 65 + "]" * 65, 1)])
def test_nesting_deeper_than_the_limit_names_its_line(parser, doc, line):
    with pytest.raises(ConfigError, match=rf"nesting deeper than 64 levels at line {line}; refused"):
        yaml_input.parse(doc, "t.yaml")


def test_nesting_at_the_limit_and_repeated_aliases_are_read(parser):
    at_limit = "[" * 64 + "1" + "]" * 64
    assert yaml_input.parse(at_limit, "t.yaml") is not None
    aliases = "a: &x [[1, 2], [3]]\nb: [*x, *x, *x]\n"
    assert yaml_input.parse(aliases, "t.yaml")["b"][2] == [[1, 2], [3]]
