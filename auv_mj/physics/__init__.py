"""The vehicle and its physics: parameters, the MJCF model, MuJoCo hydrodynamics, the analytic 3-DOF
model, both plants and the open-loop manoeuvres (docs/model.md §1, §7)."""
