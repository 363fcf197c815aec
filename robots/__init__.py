"""The BILL-E robot model (cell, carrying, actions, durations) and the port through which a
robot is driven: simulated here, or a hardware bridge elsewhere."""
