"""Adapters to the outside world: the `tilebots` command line, and (in later issues) Zenoh and
Rerun. They subscribe to planner progress and executor events; nothing in the core imports
this package."""
