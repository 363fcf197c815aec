"""The records every stage of the executor shares: tasks, the schedule and its file format,
the scheduling records, events and observers, the journal, lower bounds and metrics. It imports
no other stage."""
