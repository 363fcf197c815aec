"""Asynchronous execution: the action dependency graph of a checked schedule (graph.py) and the
dispatching of its steps to robots that each run at their own pace."""
