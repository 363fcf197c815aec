"""The scheduler: the tick loop (loop.py) and its parts, the ground, the robots, the task
book, traffic, relays and sleepers. Imports the core, the searches and the rules."""
