"""Experiments built on the closed loop: the comparison study, the paper's reproduction, the shipped
tuned gains and the real-time hardware-in-the-loop mode."""
