"""StreamHealth snapshots -> diagnostic_msgs/DiagnosticArray."""
from __future__ import annotations

from ganav_core.monitor import DiagnosticLevel


def status_level(snapshot: dict, stale_after_s: float, new_bad: int) -> tuple[DiagnosticLevel, str]:
    age = snapshot.get("input_age_s")
    if age is None:
        return DiagnosticLevel.WARN, "waiting for input"
    if age > stale_after_s:
        return DiagnosticLevel.STALE, f"no input for {age:.1f} s"
    if new_bad:
        return DiagnosticLevel.WARN, f"{new_bad} malformed messages dropped since the last report"
    return DiagnosticLevel.OK, f"{snapshot['rate_hz']:.1f} Hz"


def make_diagnostics(stamp, name: str, hardware_id: str, level: DiagnosticLevel, message: str, values: dict):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    status = DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id=hardware_id)
    status.values = [KeyValue(key=k, value=f"{v:.3f}" if isinstance(v, float) else str(v)) for k, v in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array


def diagnostics_values(array) -> dict[str, str]:
    """The key/values of the first status (tests and tools read them back)."""
    return {kv.key: kv.value for kv in array.status[0].values}
