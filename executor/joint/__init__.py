"""The joint search over several robots at once (search.py) and its use at a scheduler's
stall (rescue.py), handed to the scheduler as its stall hook. Builds on the scheduler."""
