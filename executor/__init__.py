"""Turns a plan into a tick-by-tick schedule for one or several BILL-E robots and simulates it."""
