"""Delivering events to observers so that no observer can take a run down.

An observer that raises (a dead viewer connection, a full disk under a journal, a bug) is
detached at once, named in one warning on stderr (through :mod:`logging`, which prints a bare
warning when nothing else is configured) and reported in the run's result; the run and the
other observers carry on, and the other observers still get the :class:`Finished` event.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable

from tilebots.executor.core.events import Event, Observer

LOG = logging.getLogger("tilebots.executor")


def observer_name(observer: object) -> str:
    """A readable name: the observer's ``name``, else its function or class name."""
    name = getattr(observer, "name", None)
    if isinstance(name, str) and name:
        return name
    qualified = getattr(observer, "__qualname__", None)
    if isinstance(qualified, str):
        return qualified
    return type(observer).__name__


class Observers:
    """The observers of one run; :meth:`emit` delivers an event to every live one."""

    def __init__(self, observers: Iterable[Observer] = ()) -> None:
        self._live: list[Observer] = list(observers)
        self.dropped: list[str] = []
        """One line per detached observer: its name and the error that detached it."""

    def emit(self, event: Event) -> None:
        for observer in tuple(self._live):
            try:
                observer(event)
            except Exception as error:  # any failure of an observer is the observer's own
                self._live.remove(observer)
                line = f"{observer_name(observer)}: {type(error).__name__}: {error}"
                self.dropped.append(line)
                LOG.warning("tilebots: warning: observer dropped, the run goes on: %s", line)

    def __bool__(self) -> bool:
        return bool(self._live)
