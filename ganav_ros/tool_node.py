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


class BackgroundSpin:
    """Spins `executor` in a daemon thread until `stop()`, which returns only once the thread has left
    the executor. rclpy's own `Executor.shutdown()` does not wait for a spinning thread, and a thread
    still inside `spin_once` while its node and context are destroyed can abort the process or spin
    at full CPU forever, starving the thread that is trying to shut it down."""

    def __init__(self, executor) -> None:
        self.executor = executor
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        from rclpy.executors import ExternalShutdownException, ShutdownException

        context = self.executor.context
        while not self._stop.is_set() and context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except (ExternalShutdownException, ShutdownException):
                break

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._thread.join(timeout)
        self.executor.shutdown(timeout_sec=timeout)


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
        self._spinner = BackgroundSpin(self.executor)

    def close(self) -> None:
        import rclpy

        self._spinner.stop()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
