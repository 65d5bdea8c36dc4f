"""carbody_monitor: vibration monitoring of high-speed train car bodies with underframe rotating equipment."""

__version__ = "0.1.0"
