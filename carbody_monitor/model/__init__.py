"""The vertical model: parameters, beam modes, assembly, FRFs, track, time synthesis, studies.

numpy/scipy only; never imports rclpy.
"""
