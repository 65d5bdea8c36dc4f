"""YAML nested too deep is refused with the line of the first collection too deep, whichever parser reads it
(libyaml's, counted on the composed nodes, or PyYAML's own, counted on its events), aliases counted once."""

from __future__ import annotations

import pytest
import yaml
from testpaths import ROOT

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


#: every plain form: YAML 1.1 booleans and nulls, ints (hex, octal, underscores, sexagesimal), floats (YAML 1.2
#: exponents, .inf, .nan), quoted scalars, a later duplicate key, keys that are numbers or booleans, flow forms
PLAIN = (
    "a: yes\nb: Off\nc: ~\nd: null\ne:\nf: 0x1F\ng: 0o17\nh: 1_000\ni: 1:30\nj: -2E-5\nk: .inf\nl: '1e3'\n"
    "m: \"x\\ty\"\nn: 1\nn: 2\n3: three\ntrue: t\n1.5: f\no: [1, [2, {p: q}], {}]\nr: |\n  text\n  block\n"
)
#: forms left to PyYAML's constructor: aliases, a merge key, a timestamp, binary, a set, a local tag, a complex key
NOT_PLAIN = (
    "a: &x [1]\nb: *x\n",
    "base: &b {x: 1}\nd:\n  <<: *b\n  y: 2\n",
    "t: 2024-01-02 03:04:05\n",
    "b: !!binary aGVsbG8=\n",
    "s: !!set {a, b}\n",
    "? [1, 2]\n: v\n",
)


def _pyyaml(text):
    loader = yaml_input.Loader("")
    try:
        return loader.construct_document(yaml_input.compose(text, "t.yaml"))
    finally:
        loader.dispose()


def _typed(v):
    """A value with the type of every part, so that 1 == 1.0 == True do not pass for each other."""
    if isinstance(v, dict):
        return {(type(k).__name__, k): _typed(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_typed(x) for x in v]
    return (type(v).__name__, "nan" if v != v else v)


def test_plain_documents_are_built_as_pyyamls_constructor_builds_them(parser):
    """The packaged configurations, the bags' metadata.yaml and every plain form, built by the plain path."""
    docs = [PLAIN] + [p.read_text() for p in sorted([*ROOT.glob("config/**/*.yaml"), *ROOT.glob("bags/*/metadata.yaml"),
                                                    *ROOT.glob("test/data/**/metadata.yaml")])]
    assert len(docs) > 15
    for text in docs:
        node = yaml_input.compose(text, "t.yaml")
        assert _typed(yaml_input._plain(node, set())) == _typed(_pyyaml(text))
        assert _typed(yaml_input.parse(text, "t.yaml")) == _typed(_pyyaml(text))


@pytest.mark.parametrize("text", NOT_PLAIN)
def test_other_documents_are_left_to_pyyamls_constructor(parser, text):
    with pytest.raises(yaml_input._NotPlainError):
        yaml_input._plain(yaml_input.compose(text, "t.yaml"), set())
    if text.startswith("?"):  # a list as a key: PyYAML's own error, named as the others are
        with pytest.raises(ConfigError, match=r"t\.yaml: malformed YAML"):
            yaml_input.parse(text, "t.yaml")
    else:
        assert _typed(yaml_input.parse(text, "t.yaml")) == _typed(_pyyaml(text))


def test_a_tree_of_more_nodes_than_the_limit_is_refused_without_aliases_too(parser, monkeypatch):
    monkeypatch.setattr(yaml_input, "MAX_NODES", 1000)
    with pytest.raises(ConfigError, match="more than 1000 nodes"):
        yaml_input.parse("[" + "0, " * 1000 + "]", "t.yaml")  # the list and its 1000 items
    assert len(yaml_input.parse("[" + "0, " * 999 + "]", "t.yaml")) == 999
    with pytest.raises(ConfigError, match="more than 1000 nodes"):  # an alias's expansion counted as such
        yaml_input.parse("a: &x [" + "0, " * 300 + "]\nb: [*x, *x, *x]\n", "t.yaml")


def _tags(node):
    """Every node's (kind, tag, value) in document order."""
    if isinstance(node, yaml.ScalarNode):
        return [("scalar", node.tag, node.value)]
    kids = [c for kv in node.value for c in kv] if isinstance(node, yaml.MappingNode) else node.value
    return [(type(node).__name__, node.tag, None)] + [t for c in kids for t in _tags(c)]


def test_libyamls_kept_scalar_tags_are_the_resolvers_own(monkeypatch):
    """libyaml's loader keeps the tags of short scalars: read twice (the second time from what is kept), with
    the store emptied when full, and with the same word plain and quoted, every tag is PyYAML's resolver's."""
    if yaml_input.PARSER is yaml_input.Loader:
        pytest.skip("PyYAML without libyaml here")  # not the case on either CI lane
    docs = [PLAIN, "a: 1e3\nb: '1e3'\nc: \"yes\"\nd: yes\ne: " + "1" * 80 + "\n",
            (ROOT / "config/analysis.yaml").read_text()]
    want = [_tags(yaml.compose(text, Loader=yaml_input.Loader)) for text in docs]
    monkeypatch.setattr(yaml_input, "_TAGS", {})
    for _ in range(2):
        assert [_tags(yaml_input.compose(text, "t.yaml")) for text in docs] == want
    assert ("1e3", (True, False)) in yaml_input._TAGS and ("1e3", (False, True)) in yaml_input._TAGS
    assert not any(len(text) > yaml_input._TAG_TEXT for text, _ in yaml_input._TAGS)
    monkeypatch.setattr(yaml_input, "_TAGS_KEPT", 5)
    monkeypatch.setattr(yaml_input, "_TAGS", {})
    assert [_tags(yaml_input.compose(text, "t.yaml")) for text in docs] == want
    assert len(yaml_input._TAGS) <= 5
