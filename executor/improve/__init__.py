"""What improves a finished schedule: retiming, other orders of the moves, an extra
robot's exchange of ticks, and parking the robots that are not needed. Builds on the core
and the rules."""
