"""The Rerun adapter: a run drawn in the Rerun viewer, live and as a saved ``.rrd`` recording.

- :class:`~tilebots.bridge.rerun_adapter.execution.ExecutionLogger` is a plain executor
  observer: it needs nothing but the event stream (``tilebots.executor.core.events``), so the same
  logger draws a run executed here or one whose events arrive over the network.
- :class:`~tilebots.bridge.rerun_adapter.planning.PlanningLogger` is a planner progress
  callback; it reads the RRT* tree read-only and draws it batched (snapshots every k nodes).
- :mod:`~tilebots.bridge.rerun_adapter.session` opens one recording per run on the sinks the
  user asked for (viewers started on 127.0.0.1, a running viewer, a file) and closes it so that a
  saved file is complete, a lost viewer costs one warning and every viewer started is reaped.

Entity layout, colours and the default blueprint: :mod:`~tilebots.bridge.rerun_adapter.scene`
and :mod:`~tilebots.bridge.rerun_adapter.layout`; README "Watching runs in Rerun".
"""
