"""The BILL-E robot model and the port through which a robot is driven."""
