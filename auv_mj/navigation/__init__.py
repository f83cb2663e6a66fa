"""Navigation: sensor models (compass, gyro, DVL, position fixes) and the EKF the autopilot reads.

`config` (the ``[navigation]`` table), `layout` (the packed arrays), `sensors` (sensor models and
per-seed draws), `ekf` (time and measurement updates), `runtime` (one control update of sensors +
filter, shared by the compiled loop, the reference loop and the HIL controller). docs/model.md §8.
"""
