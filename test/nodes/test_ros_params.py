"""ParameterBinding: declared with descriptors, validated on-set, applied post-set only when committed."""

from __future__ import annotations

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from testpaths import ROOT

from carbody_monitor.analysis.params import LIVE, AnalysisParams, load_analysis_params
from carbody_monitor.nodes.binding import ParameterBinding


def test_validate_on_set_apply_post_set_and_a_refusal_elsewhere_changes_nothing():
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node("binding_probe", context=ctx)
        binding = ParameterBinding(node, AnalysisParams, load_analysis_params())
        applied: list[float] = []
        binding.on_change(lambda p: applied.append(p.limit_gm))
        assert set(LIVE) == {
            "prominence_db",
            "limit_gm",
            "error_margin",
            "cusum_h",
            "min_duration_s",
            "growth_ratio",
            "publish_psd",
            "error_confidence",
            "warn_confidence",
            "false_detection",
            "mount_change",
            "mount_broken",
            "bearing_error_ratio",
        }
        desc = node.describe_parameter("limit_gm")
        assert "g*m" in desc.description and not desc.read_only
        assert node.describe_parameter("resolution_hz").read_only

        bad = node.set_parameters([Parameter("limit_gm", value=-1.0)])[0]
        assert not bad.successful and "limit_gm" in bad.reason and applied == []

        def veto(params: list[Parameter]) -> SetParametersResult:
            return SetParametersResult(successful=False, reason="vetoed by another callback")

        node.add_on_set_parameters_callback(veto)
        res = node.set_parameters([Parameter("limit_gm", value=9.0)])[0]
        assert not res.successful and applied == [] and binding.value.limit_gm == 4.0

        node.remove_on_set_parameters_callback(veto)
        assert node.set_parameters([Parameter("limit_gm", value=9.0)])[0].successful
        assert applied == [9.0] and binding.value.limit_gm == 9.0
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_a_node_in_a_car_namespace_applies_the_shipped_parameter_file(tmp_path):
    """`-r __ns:=/car05 --params-file config/analysis.yaml`: the file's `/**/analysis_node` key matches."""
    import os
    import subprocess

    from rclpy.parameter_client import AsyncParameterClient
    from rosutil import BIN, Probe, stop

    shipped = (ROOT / "config" / "analysis.yaml").read_text()
    assert shipped.count("prominence_db: 10.0") == 1
    edited = tmp_path / "analysis.yaml"  # the shipped file with one value a default cannot explain
    edited.write_text(shipped.replace("prominence_db: 10.0", "prominence_db: 13.5"))
    cmd = [str(BIN / "analysis_node"), "--ros-args", "-r", "__ns:=/car05", "--params-file", str(edited)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    try:
        with Probe() as probe:
            client = AsyncParameterClient(probe.node, "/car05/analysis_node")
            assert client.wait_for_services(timeout_sec=20.0)
            for _ in range(3):  # a request sent as the service's reader matches can be lost on a loaded machine
                future = client.get_parameters(["prominence_db", "resolution_hz"])
                if probe.spin_until(future.done, 10.0):
                    break
            assert future.done(), "/car05/analysis_node/get_parameters did not answer 3 requests in 10 s each"
            values = [v.double_value for v in future.result().values]
            assert values == [13.5, 0.25]
    finally:
        code, _, err = stop(proc)
    assert code == 0, err
