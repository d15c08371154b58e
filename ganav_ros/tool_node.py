"""An rclpy node of a command-line tool (replay, record): its own context, spun in a background
thread, and shut down in the order that never aborts the process."""
from __future__ import annotations

import signal
import threading


def interrupt_on(*signals: int):
    """These signals (SIGTERM from systemd or `docker stop`, ...) raise KeyboardInterrupt in the main
    thread like Ctrl-C, so a command's `finally` closes what it holds. Returns the undo; off the
    main thread (where Python cannot set handlers) nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = {s: signal.signal(s, interrupt) for s in signals}
    return lambda: [signal.signal(s, h if h is not None else signal.SIG_DFL) for s, h in previous.items()]


class SpunNode:
    """`spun = SpunNode("ganav_replay"); spun.node...; spun.close()`.

    `rclpy_signals=False` leaves SIGINT and SIGTERM to the caller's own handlers (which must reach a
    `finally` that closes a recording)."""

    def __init__(self, name: str, rclpy_signals: bool = True) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        options = SignalHandlerOptions.ALL if rclpy_signals else SignalHandlerOptions.NO
        rclpy.init(context=self.context, signal_handler_options=options)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = threading.Thread(target=self.executor.spin, daemon=True)
        self._spinner.start()

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self._spinner.join(5.0)  # a spin thread still waiting when the context goes aborts the process
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
