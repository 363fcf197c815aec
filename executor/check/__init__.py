"""The rules of a schedule, apart from any way of making one: the tick rules (rules.py), with
what one robot may do (actions.py) and the rule that the tiles stay one piece, which the pick
rules share (connectivity.py); a whole schedule replayed against them (replay.py), and the
rules of picks (pick_rules.py). Imports only the core."""
