"""Every setting declared once: config/<node>.yaml and the README's tables are what the declarations make.

(In ``nodes/`` beside the nodes whose parameters they are; no rclpy is needed for these checks.)
"""

from __future__ import annotations

import dataclasses

import pytest
import yaml
from testpaths import CONFIG, ROOT

from carbody_monitor.nodes import param_files
from carbody_monitor.schema import build, ros_section


@pytest.mark.parametrize("node", sorted(param_files.NODES))
def test_the_parameter_file_is_made_from_the_declarations(node):
    _, name, _ = param_files.NODES[node]
    assert (CONFIG / name).read_text() == param_files.param_file(node), f"config/{name}: run `make params`"


@pytest.mark.parametrize("node", sorted(param_files.NODES))
def test_the_parameter_file_loads_back_to_the_dataclass_defaults(node):
    cls, name, _ = param_files.NODES[node]
    section = ros_section(yaml.safe_load((CONFIG / name).read_text()), name, node)
    assert build(cls, section, source=name) == cls()
    assert set(section) == {f.name for f in dataclasses.fields(cls)}


def test_the_readme_tables_are_made_from_the_declarations():
    readme = (ROOT / "README.md").read_text()
    block = readme.split(param_files.BEGIN, 1)[1].split(param_files.END, 1)[0]
    assert block == "\n" + param_files.readme_tables(), "README parameter tables: run `make params`"


@pytest.mark.parametrize("node", ["analysis_node", "recorder_node"])
def test_the_onboard_file_sets_only_declared_parameters_with_valid_values(node):
    cls, _, _ = param_files.NODES[node]
    data = yaml.safe_load((CONFIG / "onboard.yaml").read_text())
    section = ros_section(data, "onboard.yaml", node)  # "/**" merged with the node's own section
    p = build(cls, section, source="onboard.yaml")
    assert p.car == "in_service" and p.monitored == "ventilator_980"  # set once, for both nodes, in "/**"
