"""The closed loop: scenarios, disturbances, thrust allocation, metrics and the runner that steps
guidance, control and plant together (docs/architecture.md)."""
