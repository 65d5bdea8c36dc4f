"""The recorder's output kept safe: writes guarded against failures, the periodic flush, the close, the status.

:class:`RecorderSink` is a part of :class:`~carbody_monitor.nodes.recorder_node.RecorderNode` (its only user). A
failure to write (a full disk, a vanished or unwritable output folder) stops the recording cleanly: the chunks
already flushed stay readable, later messages are counted as dropped, and ``/diagnostics`` carries
``<ns>/recorder_node: bag`` at ERROR with the reason until the node is stopped (OK while recording).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

from carbody_monitor.bag.errors import BagError
from carbody_monitor.nodes.binding import HELD_SIGNALS
from carbody_monitor.nodes.recording import recorder_status
from carbody_monitor.onboard.events import EventArchive
from carbody_monitor.wire.messages import diagnostics_cdr


class RecorderSink:
    """The bag writer or event archive of a recorder node, and its failure (see the module doc)."""

    writer: Any
    archive: EventArchive | None
    out: str
    failure: str | None
    count: int
    dropped: int
    inactive: int
    bad_inputs: int
    diag_pub: Any
    active: bool
    configured: bool

    if TYPE_CHECKING:  # what the node (an rclpy Node) provides
        def get_logger(self) -> Any: ...
        def get_clock(self) -> Any: ...
        def get_namespace(self) -> str: ...

    def _guard(self, fn: Any, *args: Any, n: int = 1) -> bool:
        """Call a writer method, SIGINT and SIGTERM held back meanwhile (:class:`HeldSignals`); a failed write
        stops the recording (True when it worked; its ``n`` messages are counted dropped when it did not)."""
        if self.failure is not None:
            self.dropped += n
            return False
        try:
            with HELD_SIGNALS:  # SIGINT cannot cut a record in half
                fn(*args)
            return True
        except (OSError, BagError) as exc:  # BagError: a write the archive cannot take (the node keeps running)
            self._fail(exc if isinstance(exc, OSError) else str(exc))
            self.dropped += n
            return False

    def _fail(self, exc: OSError | str) -> None:
        if self.failure is not None:
            return
        why = exc if isinstance(exc, str) else f"{exc.strerror or exc} ({type(exc).__name__}, errno {exc.errno})"
        where = self.writer.path if self.writer is not None else self.out
        self.failure = (
            f"recording stopped: {why}; the {self.count} messages flushed before stay readable "
            f"(carbody-monitor bag recover {where} FIXED)"
        )
        if self.writer is not None:
            self.writer.abandon()
        self.get_logger().error(self.failure)
        self._publish_status()

    def _flush(self) -> None:
        if self.failure is not None or (self.writer is None and self.archive is None):
            return
        if self.archive is not None:
            if not self.archive.root.is_dir():
                self._fail(f"the archive folder {self.archive.root} vanished")
                return
            self._guard(self.archive.tick, self.get_clock().now().nanoseconds)
            return
        current = self.writer.path / self.writer.files[-1].path if self.writer.files else self.writer.path
        if not self.writer.path.is_dir() or not current.is_file():
            # writes to a deleted folder succeed on Linux (the inode lives on) and are lost: stop instead
            self._fail(f"the output folder {self.writer.path} vanished")
            return
        self._guard(self.writer.flush)

    def _publish_status(self) -> None:
        state = "active" if self.active else "inactive" if self.configured else "unconfigured"
        report = self.archive.report() if self.archive is not None else None
        status = recorder_status(self.get_namespace().strip("/"), state, self.failure, str(self.out),
                                 {"messages": self.count, "dropped": self.dropped, "inactive": self.inactive,
                                  "bad_inputs": self.bad_inputs}, report)
        try:
            self.diag_pub.publish(diagnostics_cdr(self.get_clock().now().nanoseconds * 1e-9, [status]))
        except Exception:  # the context is shutting down (a signal): the status goes to stderr instead
            print(f"recorder_node: {status.level}: {status.message}", file=sys.stderr)

    def close(self) -> None:
        if self.writer is None and self.archive is None:
            return
        if self.failure is None:
            try:
                if self.archive is not None:
                    self.archive.close()
                else:
                    self.writer.close()
            except (OSError, BagError) as exc:
                self._fail(str(exc))
        # the ROS context may already be shut down (signal): report on stderr, not rosout
        if self.failure is None:
            print(f"recorder_node: closed {self.out} ({self.count} messages)", file=sys.stderr)
        else:
            print(f"recorder_node: {self.failure}; {self.dropped} messages dropped", file=sys.stderr)
