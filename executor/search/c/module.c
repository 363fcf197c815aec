/* The module tilebots.executor.search._searches: the scheduler's hottest searches compiled, the
 * same functions with the same results as their Python versions (the same dict insertion
 * order, the same walk or track among equal ones): walks.py's breadth-first searches
 * (walks.c) and paths.py's space-time search (tracks.c). walks.py and paths.py use these when
 * the extension was built and keep their Python versions as the reference
 * (tests/executor/test_walks.py and test_paths.py compare the two).
 *
 * Arguments as in Python: ``neighbours`` a list (or tuple) of tuples of cell indices,
 * ``walkable`` a byte mask over the flat cells (any object with the buffer protocol, else
 * anything bytearray() takes). Dict keys are the int objects of the ``neighbours`` tuples
 * themselves, so building a table allocates one int per distance level, not one per cell.
 */
#include "searches.h"

static PyMethodDef methods[] = {
    {"distances_to", searches_distances_to, METH_VARARGS,
     "distances_to(neighbours, walkable, goals, step, wanted=()) -> dict: walks.distances_to"},
    {"walk", searches_walk, METH_VARARGS,
     "walk(neighbours, walkable, start, targets, blocked) -> list | None: walks.walk"},
    {"spread", searches_spread, METH_VARARGS,
     "spread(neighbours, walkable, start, blocked) -> dict: walks.spread"},
    {"connects", searches_connects, METH_VARARGS,
     "connects(neighbours, walkable, start, targets, blocked) -> bool: walks.connects"},
    {"search", searches_search, METH_VARARGS,
     "search(neighbours, start, start_tick, goals, at, final, last_use, horizon, move_ticks, "
     "budget, heuristic) -> (cells | None, settled): paths.find_track's search"},
    {"changed_distances", searches_changed_distances, METH_VARARGS,
     "changed_distances(neighbours, walkable, goals, step, table, cell) -> dict | None: "
     "walks.changed_distances"},
    {"reserve", searches_reserve, METH_VARARGS,
     "reserve(tracks, now) -> (at, final, last_use, horizon): paths.Reservations' tables"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_searches",
    "The searches of tilebots.executor.walks and paths, compiled (the same results).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__searches(void) { return PyModule_Create(&module); }
