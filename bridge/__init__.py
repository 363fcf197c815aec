"""Adapters to the outside world: the `tilebots` command line (``cli``), robots over Zenoh
(``zenoh_adapter``: hardware bridges, the event stream, a reference bridge) and the Rerun
viewer and recordings (``rerun_adapter``). They subscribe to planner progress and executor
events; nothing in the core imports this package."""
