/* walks.py's breadth-first searches, compiled: distances_to, walk, spread, connects. */
#include "searches.h"

/* A cell waiting for its level of ``cost``: goals in ``goals`` order first, then the cells
 * the level before reached, in the order it reached them (``sequence``), as in Python. */
typedef struct {
    long long cost;
    long long sequence;
    Py_ssize_t cell;
    PyObject *object; /* borrowed */
} Entry;

typedef struct {
    Entry *entries;
    Py_ssize_t length, capacity;
} Entries;

static int entries_push(Entries *list, Entry entry) {
    Entry *entries = room(list->entries, list->length, list->capacity, sizeof *entries,
                          &list->capacity);
    if (entries == NULL) return -1;
    list->entries = entries;
    list->entries[list->length++] = entry;
    return 0;
}

static int entry_order(const void *a, const void *b) {
    const Entry *x = (const Entry *)a, *y = (const Entry *)b;
    if (x->cost != y->cost) return x->cost < y->cost ? -1 : 1;
    return x->sequence < y->sequence ? -1 : (x->sequence > y->sequence);
}

/* distances_to(neighbours, walkable, goals, step, wanted=()) -> dict: walks.distances_to (a
 * goal's cell takes its cheapest level; a level's cells expand into the level one step
 * dearer; with ``wanted`` cells, the search stops after the level that gave the last of them
 * a distance). The levels come from two lists: the walkable goals sorted by cost (in
 * ``goals`` order within a cost), and the cells the levels reached, in the order they were
 * reached: their costs never decrease, since the levels go by increasing cost. A level's
 * goals come before its reached cells, as in Python; a cell is queued once, for the first
 * (cheapest) level that reaches it. */
PyObject *searches_distances_to(PyObject *self, PyObject *args) {
    PyObject *neighbours, *walkable, *goals, *wanted_in = NULL;
    long long step;
    if (!PyArg_ParseTuple(args, "OOO!L|O", &neighbours, &walkable, &PyDict_Type, &goals, &step,
                          &wanted_in))
        return NULL;
    if (step < 1) {
        PyErr_SetString(PyExc_ValueError, "step must be at least 1");
        return NULL;
    }
    Mask mask = {NULL, 0};
    Neighbours nbs = {NULL, NULL, 0};
    Entries sources = {NULL, 0, 0}, queue = {NULL, 0, 0};
    PyObject *found = NULL, *value = NULL;
    unsigned char *wanted = NULL, *queued = NULL;
    Py_ssize_t missing = 0;
    if (mask_copy(walkable, &mask) != 0 || neighbours_open(neighbours, &nbs) != 0) goto fail;
    found = PyDict_New();
    wanted = (unsigned char *)calloc(mask.size > 0 ? (size_t)mask.size : 1, 1);
    queued = (unsigned char *)calloc(mask.size > 0 ? (size_t)mask.size : 1, 1);
    if (found == NULL) goto fail;
    if (wanted == NULL || queued == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    {
        Py_ssize_t position = 0;
        PyObject *key, *cost_object;
        while (PyDict_Next(goals, &position, &key, &cost_object)) {
            Py_ssize_t cell;
            if (cell_of(key, mask.size, &cell) != 0) goto fail;
            if (!mask.open[cell]) continue;
            long long cost = PyLong_AsLongLong(cost_object);
            if (cost == -1 && PyErr_Occurred()) goto fail;
            Entry entry = {cost, sources.length, cell, key};
            if (entries_push(&sources, entry) != 0) goto fail;
        }
        if (sources.length > 1)
            qsort(sources.entries, (size_t)sources.length, sizeof(Entry), entry_order);
    }
    if (wanted_in != NULL) {
        PyObject *iterator = PyObject_GetIter(wanted_in);
        if (iterator == NULL) goto fail;
        PyObject *item;
        while ((item = PyIter_Next(iterator)) != NULL) {
            Py_ssize_t cell = PyLong_AsSsize_t(item);
            Py_DECREF(item);
            if (cell == -1 && PyErr_Occurred()) {
                Py_DECREF(iterator);
                goto fail;
            }
            if (cell < 0 || cell >= mask.size) {
                missing = -1; /* never found: the search runs to the end */
                continue;
            }
            if (!wanted[cell]) {
                wanted[cell] = 1;
                if (missing >= 0) missing++;
            }
        }
        Py_DECREF(iterator);
        if (PyErr_Occurred()) goto fail;
    }
    int stopping = missing != 0; /* the Python version stops only if it wanted some */
    Py_ssize_t next_source = 0, next_queued = 0;
    while (next_source < sources.length || next_queued < queue.length) {
        long long cost;
        if (next_queued == queue.length)
            cost = sources.entries[next_source].cost;
        else if (next_source == sources.length)
            cost = queue.entries[next_queued].cost;
        else {
            cost = sources.entries[next_source].cost;
            if (queue.entries[next_queued].cost < cost) cost = queue.entries[next_queued].cost;
        }
        /* One level: its goals, then the cells the level before reached. */
        for (int part = 0; part < 2; part++) {
            Entries *list = part ? &queue : &sources;
            Py_ssize_t *index = part ? &next_queued : &next_source;
            while (*index < list->length && list->entries[*index].cost == cost) {
                Entry entry = list->entries[(*index)++];
                if (!mask.open[entry.cell]) continue;
                mask.open[entry.cell] = 0;
                if (value == NULL) {
                    value = PyLong_FromLongLong(cost);
                    if (value == NULL) goto fail;
                }
                if (PyDict_SetItem(found, entry.object, value) != 0) goto fail;
                if (wanted[entry.cell] == 1) {
                    wanted[entry.cell] = 2;
                    if (missing > 0) missing--;
                }
                PyObject *row = around(&nbs, entry.cell);
                if (row == NULL) goto fail;
                Py_ssize_t count = PyTuple_GET_SIZE(row);
                for (Py_ssize_t j = 0; j < count; j++) {
                    PyObject *item = PyTuple_GET_ITEM(row, j);
                    Py_ssize_t nb;
                    if (cell_of(item, mask.size, &nb) != 0) goto fail;
                    if (!mask.open[nb] || queued[nb]) continue;
                    queued[nb] = 1;
                    Entry reached = {cost + step, 0, nb, item};
                    if (entries_push(&queue, reached) != 0) goto fail;
                }
            }
        }
        Py_CLEAR(value);
        if (stopping && missing == 0) break;
    }
    free(mask.open);
    free(wanted);
    free(queued);
    free(sources.entries);
    free(queue.entries);
    Py_DECREF(nbs.fast);
    return found;
fail:
    free(mask.open);
    free(wanted);
    free(queued);
    free(sources.entries);
    free(queue.entries);
    Py_XDECREF(nbs.fast);
    Py_XDECREF(found);
    Py_XDECREF(value);
    return NULL;
}

/* The cells reached from ``start`` in breadth-first order, each with its parent's index in
 * ``order`` (-1 for the start); ``targets`` marked 2 in ``open`` stop the search at the first
 * one reached (returned in ``*hit`` as its index, else -1). */
static int breadth_first(const Neighbours *nbs, Mask *mask, Py_ssize_t start,
                         PyObject *start_object, Cells *order, Py_ssize_t **parents,
                         Py_ssize_t *hit) {
    *hit = -1;
    *parents = (Py_ssize_t *)malloc((mask->size > 0 ? (size_t)mask->size : 1) *
                                    sizeof(Py_ssize_t));
    if (*parents == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    mask->open[start] = 0;
    if (cells_push(order, start, start_object) != 0) return -1;
    (*parents)[0] = -1;
    for (Py_ssize_t i = 0; i < order->length; i++) {
        PyObject *row = around(nbs, order->cells[i]);
        if (row == NULL) return -1;
        Py_ssize_t count = PyTuple_GET_SIZE(row);
        for (Py_ssize_t j = 0; j < count; j++) {
            PyObject *item = PyTuple_GET_ITEM(row, j);
            Py_ssize_t nb;
            if (cell_of(item, mask->size, &nb) != 0) return -1;
            unsigned char mark = mask->open[nb];
            if (!mark) continue;
            mask->open[nb] = 0;
            (*parents)[order->length] = i;
            if (cells_push(order, nb, item) != 0) return -1;
            if (mark == 2) {
                *hit = order->length - 1;
                return 0;
            }
        }
    }
    return 0;
}

/* What walk and connects start from: a copy of the mask less the blocked cells, the
 * neighbours, the targets (their int objects kept in ``keep``) and the start. */
typedef struct {
    Mask mask;
    Neighbours nbs;
    Cells goal;
    PyObject *keep;
    Py_ssize_t start;
} Ends;

/* Fills ``ends``: 1 where the start is a target (nothing to search), 0 ready, -1 an error. */
static int ends_open(Ends *ends, PyObject *neighbours, PyObject *walkable,
                     PyObject *start_object, PyObject *targets, PyObject *blocked) {
    if (mask_copy(walkable, &ends->mask) != 0 || neighbours_open(neighbours, &ends->nbs) != 0)
        return -1;
    ends->keep = PyList_New(0);
    if (ends->keep == NULL || cell_of(start_object, ends->mask.size, &ends->start) != 0 ||
        cells_from(targets, ends->mask.size, &ends->goal, ends->keep) != 0)
        return -1;
    for (Py_ssize_t i = 0; i < ends->goal.length; i++)
        if (ends->goal.cells[i] == ends->start) return 1;
    return mark_cells(blocked, ends->mask.open, ends->mask.size, 0);
}

static void ends_close(Ends *ends) {
    free(ends->mask.open);
    Py_XDECREF(ends->nbs.fast);
    Py_XDECREF(ends->keep);
    cells_free(&ends->goal);
}

/* walk(neighbours, walkable, start, targets, blocked) -> list | None: walks.walk. */
PyObject *searches_walk(PyObject *self, PyObject *args) {
    PyObject *neighbours, *walkable, *start_object, *targets, *blocked = NULL;
    if (!PyArg_ParseTuple(args, "OOOO|O", &neighbours, &walkable, &start_object, &targets,
                          &blocked))
        return NULL;
    Ends ends = {{NULL, 0}, {NULL, NULL, 0}, {0}, NULL, 0};
    Cells order = {0};
    Py_ssize_t *parents = NULL;
    PyObject *route = NULL;
    int opened = ends_open(&ends, neighbours, walkable, start_object, targets, blocked);
    if (opened < 0) goto fail;
    if (opened == 1) {
        route = PyList_New(1);
        if (route == NULL) goto fail;
        Py_INCREF(start_object);
        PyList_SET_ITEM(route, 0, start_object);
        goto done;
    }
    for (Py_ssize_t i = 0; i < ends.goal.length; i++)
        if (ends.mask.open[ends.goal.cells[i]]) ends.mask.open[ends.goal.cells[i]] = 2;
    Py_ssize_t hit;
    if (breadth_first(&ends.nbs, &ends.mask, ends.start, start_object, &order, &parents,
                      &hit) != 0)
        goto fail;
    if (hit < 0) {
        route = Py_None;
        Py_INCREF(route);
        goto done;
    }
    Py_ssize_t length = 1;
    for (Py_ssize_t i = hit; parents[i] != -1; i = parents[i]) length++;
    route = PyList_New(length);
    if (route == NULL) goto fail;
    for (Py_ssize_t i = hit, k = length - 1; i != -1; i = parents[i], k--) {
        Py_INCREF(order.objects[i]);
        PyList_SET_ITEM(route, k, order.objects[i]);
    }
    goto done;
fail:
    Py_CLEAR(route);
done:
    ends_close(&ends);
    free(parents);
    cells_free(&order);
    return route;
}

/* spread(neighbours, walkable, start, blocked) -> dict: walks.spread. */
PyObject *searches_spread(PyObject *self, PyObject *args) {
    PyObject *neighbours, *walkable, *start_object, *blocked = NULL;
    if (!PyArg_ParseTuple(args, "OOO|O", &neighbours, &walkable, &start_object, &blocked))
        return NULL;
    Mask mask = {NULL, 0};
    Neighbours nbs = {NULL, NULL, 0};
    Cells order = {0};
    Py_ssize_t *parents = NULL;
    PyObject *parent = NULL, *none = NULL;
    Py_ssize_t start, hit;
    if (mask_copy(walkable, &mask) != 0 || neighbours_open(neighbours, &nbs) != 0) goto fail;
    if (cell_of(start_object, mask.size, &start) != 0) goto fail;
    if (mark_cells(blocked, mask.open, mask.size, 0) != 0) goto fail;
    if (breadth_first(&nbs, &mask, start, start_object, &order, &parents, &hit) != 0) goto fail;
    parent = PyDict_New();
    none = PyLong_FromLong(-1);
    if (parent == NULL || none == NULL) goto fail;
    for (Py_ssize_t i = 0; i < order.length; i++) {
        PyObject *from = parents[i] < 0 ? none : order.objects[parents[i]];
        if (PyDict_SetItem(parent, order.objects[i], from) != 0) goto fail;
    }
    goto done;
fail:
    Py_CLEAR(parent);
done:
    free(mask.open);
    free(parents);
    Py_XDECREF(nbs.fast);
    Py_XDECREF(none);
    cells_free(&order);
    return parent;
}

/* connects(neighbours, walkable, start, targets, blocked) -> bool: walks.connects (a search
 * from both ends, the smaller side first). */
PyObject *searches_connects(PyObject *self, PyObject *args) {
    PyObject *neighbours, *walkable, *start_object, *targets, *blocked = NULL;
    if (!PyArg_ParseTuple(args, "OOOO|O", &neighbours, &walkable, &start_object, &targets,
                          &blocked))
        return NULL;
    Ends ends = {{NULL, 0}, {NULL, NULL, 0}, {0}, NULL, 0};
    Cells sides[3] = {{0}, {0}, {0}}, following = {0};
    PyObject *result = NULL;
    unsigned char *side = NULL;
    int opened = ends_open(&ends, neighbours, walkable, start_object, targets, blocked);
    if (opened < 0) goto fail;
    if (opened == 1) {
        result = Py_True;
        goto answered;
    }
    ends.mask.open[ends.start] = 0;
    side = (unsigned char *)calloc(ends.mask.size > 0 ? (size_t)ends.mask.size : 1, 1);
    if (side == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    side[ends.start] = 1;
    if (cells_push(&sides[1], ends.start, NULL) != 0) goto fail;
    for (Py_ssize_t i = 0; i < ends.goal.length; i++) {
        Py_ssize_t cell = ends.goal.cells[i];
        if (ends.mask.open[cell]) {
            side[cell] = 2;
            if (cells_push(&sides[2], cell, NULL) != 0) goto fail;
        }
    }
    result = Py_False;
    while (sides[1].length && sides[2].length) {
        int mine = sides[1].length <= sides[2].length ? 1 : 2;
        int other = 3 - mine;
        following.length = 0;
        for (Py_ssize_t i = 0; i < sides[mine].length; i++) {
            PyObject *row = around(&ends.nbs, sides[mine].cells[i]);
            if (row == NULL) goto fail;
            Py_ssize_t count = PyTuple_GET_SIZE(row);
            for (Py_ssize_t j = 0; j < count; j++) {
                Py_ssize_t nb;
                if (cell_of(PyTuple_GET_ITEM(row, j), ends.mask.size, &nb) != 0) goto fail;
                unsigned char seen = side[nb];
                if (seen == other) {
                    result = Py_True;
                    goto answered;
                }
                if (!seen && ends.mask.open[nb]) {
                    side[nb] = (unsigned char)mine;
                    if (cells_push(&following, nb, NULL) != 0) goto fail;
                }
            }
        }
        Cells swap = sides[mine];
        sides[mine] = following;
        following = swap;
    }
answered:
    Py_INCREF(result); /* Py_True or Py_False, borrowed until here */
    goto done;
fail:
    result = NULL;
done:
    ends_close(&ends);
    free(side);
    for (int i = 0; i < 3; i++) cells_free(&sides[i]);
    cells_free(&following);
    return result;
}

/* changed_distances(neighbours, walkable, goals, step, table, cell) -> dict | None:
 * walks.changed_distances (``table`` itself where nothing changed, a changed copy where the
 * change is local, None where it reaches further). */
PyObject *searches_changed_distances(PyObject *self, PyObject *args) {
    PyObject *neighbours, *walkable, *goals, *table, *cell_object;
    long long step;
    if (!PyArg_ParseTuple(args, "OOO!LO!O", &neighbours, &walkable, &PyDict_Type, &goals, &step,
                          &PyDict_Type, &table, &cell_object))
        return NULL;
    Py_buffer view;
    Neighbours nbs = {NULL, NULL, 0};
    PyObject *updated = NULL;
    if (PyObject_GetBuffer(walkable, &view, PyBUF_SIMPLE) != 0) return NULL;
    const unsigned char *mask = (const unsigned char *)view.buf;
    Py_ssize_t cell;
    long long value, other;
    int found;
    if (cell_of(cell_object, view.len, &cell) != 0 || neighbours_open(neighbours, &nbs) != 0)
        goto fail;
    PyObject *row = around(&nbs, cell);
    if (row == NULL) goto fail;
    Py_ssize_t count = PyTuple_GET_SIZE(row);
    if (!mask[cell]) {
        long long removed;
        CHECK(found = lookup_object(table, cell_object, &removed));
        if (!found) goto unchanged; /* out of reach: no distance went through it */
        long long farther = removed + step;
        for (Py_ssize_t j = 0; j < count; j++) {
            PyObject *nb_object = PyTuple_GET_ITEM(row, j);
            CHECK(found = lookup_object(table, nb_object, &value));
            if (!found || value != farther) continue;
            CHECK(found = lookup_object(goals, nb_object, &value));
            if (found && value == farther) continue;
            Py_ssize_t nb;
            if (cell_of(nb_object, nbs.size, &nb) != 0) goto fail;
            PyObject *beyond = around(&nbs, nb);
            if (beyond == NULL) goto fail;
            int supported = 0;
            for (Py_ssize_t k = 0; k < PyTuple_GET_SIZE(beyond) && !supported; k++) {
                PyObject *o = PyTuple_GET_ITEM(beyond, k);
                Py_ssize_t o_cell;
                if (cell_of(o, nbs.size, &o_cell) != 0) goto fail;
                if (o_cell == cell) continue;
                CHECK(found = lookup_object(table, o, &other));
                supported = found && other == removed;
            }
            if (!supported) goto further; /* its distances went through the cell */
        }
        updated = PyDict_Copy(table);
        if (updated == NULL || PyDict_DelItem(updated, cell_object) != 0) goto fail;
        goto done;
    }
    int known = 0;
    long long least = 0;
    for (Py_ssize_t j = 0; j < count; j++) {
        CHECK(found = lookup_object(table, PyTuple_GET_ITEM(row, j), &value));
        if (found && (!known || value + step < least)) least = value + step;
        known |= found;
    }
    CHECK(found = lookup_object(goals, cell_object, &value));
    if (found && (!known || value < least)) least = value;
    known |= found;
    if (!known) goto unchanged; /* out of reach, and so is every walkable cell next to it */
    for (Py_ssize_t j = 0; j < count; j++) {
        PyObject *nb_object = PyTuple_GET_ITEM(row, j);
        Py_ssize_t nb;
        if (cell_of(nb_object, view.len, &nb) != 0) goto fail;
        CHECK(found = lookup_object(table, nb_object, &value));
        if ((mask[nb] && !found) || (found && value > least + step))
            goto further; /* it brings cells into reach, or closer */
    }
    updated = PyDict_Copy(table);
    if (updated == NULL) goto fail;
    {
        PyObject *distance = PyLong_FromLongLong(least);
        if (distance == NULL) goto fail;
        int failed = PyDict_SetItem(updated, cell_object, distance);
        Py_DECREF(distance);
        if (failed) goto fail;
    }
    goto done;
unchanged:
    updated = table;
    Py_INCREF(updated);
    goto done;
further:
    updated = Py_None;
    Py_INCREF(updated);
    goto done;
fail:
    Py_CLEAR(updated);
done:
    PyBuffer_Release(&view);
    Py_XDECREF(nbs.fast);
    return updated;
}
