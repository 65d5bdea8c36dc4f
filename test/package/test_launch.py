"""The launch files name only executables, files and parameters that exist (launch itself is not installable here).

Each launch file is parsed (not run): every ``Node(...)`` must name an executable of setup.py's
console scripts, every parameter key must be a parameter the node declares, every
``PathJoinSubstitution([..., "config", NAME])`` a shipped file, and every ``LaunchConfiguration``
a declared argument.
"""

from __future__ import annotations

import ast
import dataclasses
import re

import pytest
from testpaths import ROOT

from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.nodes.params import PlayerParams, RecorderParams
from carbody_monitor.sim.params import SimParams

LAUNCH = sorted((ROOT / "launch").glob("*.launch.py"))
PARAMS = {
    "sim_node": SimParams,
    "analysis_node": AnalysisParams,
    "recorder_node": RecorderParams,
    "player_node": PlayerParams,
}
PROCESSES = {"onboard_set": ("analysis_node", "recorder_node")}  #: executables running several nodes
ROS_PARAMS = {"use_sim_time"}  # declared by rclpy for every node


def console_scripts() -> set[str]:
    text = (ROOT / "setup.py").read_text()
    return set(re.findall(r'"(\w+) = [\w.]+:main"', text)) | set(re.findall(r'"([\w-]+) = [\w.]+:main"', text))


def calls(tree: ast.AST, name: str) -> list[ast.Call]:
    """Calls of ``name``; "Node" stands for launch_ros's Node and LifecycleNode alike."""
    names = {"Node", "LifecycleNode"} if name == "Node" else {name}
    return [
        n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id in names
    ]


LIFECYCLE = {"analysis_node", "recorder_node"}  #: the managed nodes (carbody_monitor.nodes.lifecycle)


@pytest.mark.parametrize("path", LAUNCH, ids=lambda p: p.name)
def test_the_lifecycle_nodes_are_launched_as_such_and_brought_up(path):
    """Jazzy's launch_ros: LifecycleNode needs name and namespace; a node launched with autostart false must be
    configured and then activated by the file (a ChangeState event each, the activation on reaching inactive)."""
    tree = ast.parse(path.read_text(), str(path))
    for node in calls(tree, "Node"):
        exe = ast.literal_eval(kw(node, "executable"))
        if node.func.id == "LifecycleNode":  # type: ignore[attr-defined]
            assert exe in LIFECYCLE and kw(node, "name") is not None and kw(node, "namespace") is not None
        manual = any(isinstance(e, ast.Dict) and any(ast.literal_eval(k) == "autostart" and
                                                      ast.literal_eval(v) is False for k, v in zip(e.keys, e.values,
                                                                                                   strict=True)
                                                      if isinstance(v, ast.Constant))
                     for e in kw(node, "parameters").elts)  # type: ignore[union-attr]
        if manual:
            assert node.func.id == "LifecycleNode", f"{path.name}: {exe} waits for transitions nobody sends"  # type: ignore[attr-defined]
            text = path.read_text()
            assert "TRANSITION_CONFIGURE" in text and "TRANSITION_ACTIVATE" in text and 'goal_state="inactive"' in text
            assert "bring_up(" in text


def kw(call: ast.Call, key: str) -> ast.expr | None:
    return next((k.value for k in call.keywords if k.arg == key), None)


def test_there_are_launch_files_and_setup_installs_them():
    names = {p.name for p in LAUNCH}
    assert {"monitor.launch.py", "demo.launch.py"} <= names
    assert 'glob("launch/*.launch.py")' in (ROOT / "setup.py").read_text()


@pytest.mark.parametrize("path", LAUNCH, ids=lambda p: p.name)
def test_every_node_executable_file_and_parameter_exists(path):
    tree = ast.parse(path.read_text(), str(path))
    funcs = [n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)]
    assert "generate_launch_description" in funcs
    nodes = calls(tree, "Node")
    assert nodes, f"{path.name} starts no node"
    scripts = console_scripts()
    for node in nodes:
        exe = ast.literal_eval(kw(node, "executable"))
        assert kw(node, "package") is not None
        assert exe in scripts, f"{path.name}: executable {exe} is not a console script"
        fields = {f.name for n in PROCESSES.get(exe, (exe,)) for f in dataclasses.fields(PARAMS[n])} | ROS_PARAMS
        params = kw(node, "parameters")
        assert isinstance(params, ast.List)
        for entry in params.elts:
            if isinstance(entry, ast.Dict):
                for key in entry.keys:
                    name = ast.literal_eval(key)
                    assert name in fields, f"{path.name}: {exe} has no parameter {name}"
    for join in calls(tree, "PathJoinSubstitution"):
        parts = [e.value for e in join.args[0].elts if isinstance(e, ast.Constant)]  # type: ignore[attr-defined]
        if parts and parts[-1].endswith(".yaml"):
            assert (ROOT / "config" / parts[-1]).is_file(), f"{path.name}: config/{parts[-1]} does not exist"
    assert "PACKAGE = \"carbody_monitor\"" in path.read_text()
    declared = {ast.literal_eval(c.args[0]) for c in calls(tree, "DeclareLaunchArgument")}
    used = {ast.literal_eval(c.args[0]) for c in calls(tree, "LaunchConfiguration")}
    assert used <= declared, f"{path.name}: undeclared launch arguments {used - declared}"


def test_the_demo_launch_file_starts_what_the_demo_starts():
    from carbody_monitor.demo.launcher import NODES

    tree = ast.parse((ROOT / "launch" / "demo.launch.py").read_text())
    exes = {ast.literal_eval(kw(n, "executable")) for n in calls(tree, "Node")}
    assert exes == set(NODES)


def test_the_onboard_launch_file_runs_monitor_and_event_recorder_from_one_file():
    import yaml

    from carbody_monitor.schema import build, ros_section

    tree = ast.parse((ROOT / "launch" / "onboard.launch.py").read_text())
    nodes = {ast.literal_eval(kw(n, "executable")): n for n in calls(tree, "Node")}
    assert set(nodes) == {"onboard_set", "analysis_node", "recorder_node"}  # no simulator on a real car
    for exe, node in nodes.items():
        first = kw(node, "parameters").elts[0]  # type: ignore[union-attr]
        assert isinstance(first, ast.Name) and first.id == "params_file"
        assert ast.unparse(kw(node, "namespace")) == "namespace"
        # one process (the default) or two, never both: the executables' conditions are each other's negation
        want = "IfCondition(one_process)" if exe == "onboard_set" else "UnlessCondition(one_process)"
        assert ast.unparse(kw(node, "condition")) == want, exe
    # a name would rename both nodes of the one process (launch_ros passes __node:=)
    assert kw(nodes["onboard_set"], "name") is None
    doc = yaml.safe_load((ROOT / "config" / "onboard.yaml").read_text())
    assert set(doc) == {"/**", "/**/analysis_node", "/**/recorder_node"}  # "/**": what both nodes share
    analysis = build(AnalysisParams, ros_section(doc, "onboard.yaml", "analysis_node"), source="onboard.yaml")
    recorder = build(RecorderParams, ros_section(doc, "onboard.yaml", "recorder_node"), source="onboard.yaml")
    assert analysis.format == "imu" and recorder.mode == "event" and recorder.quota_mb > 0
