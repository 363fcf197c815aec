/* The breadth-first searches of walks.py, compiled: the same functions with the same
 * results (the same dict insertion order, the same walk among equal ones), for the
 * scheduler's hottest loops. walks.py uses these when the extension was built and keeps its
 * own Python versions as the reference (tests/executor/test_walks.py compares the two).
 *
 * Arguments as in walks.py: ``neighbours`` a list (or tuple) of tuples of cell indices,
 * ``walkable`` a byte mask over the flat cells (any object with the buffer protocol, else
 * anything bytearray() takes). Dict keys are the int objects of the ``neighbours`` tuples
 * themselves, so building a table allocates one int per distance level, not one per cell.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdlib.h>
#include <string.h>

/* A copy of the mask (so the search may mark cells) with its length. */
typedef struct {
    unsigned char *open;
    Py_ssize_t size;
} Mask;

static int mask_copy(PyObject *walkable, Mask *mask) {
    Py_buffer view;
    PyObject *owned = NULL;
    if (PyObject_GetBuffer(walkable, &view, PyBUF_SIMPLE) != 0) {
        PyErr_Clear();
        owned = PyByteArray_FromObject(walkable);
        if (owned == NULL) return -1;
        if (PyObject_GetBuffer(owned, &view, PyBUF_SIMPLE) != 0) {
            Py_DECREF(owned);
            return -1;
        }
    }
    mask->size = view.len;
    mask->open = (unsigned char *)malloc(view.len > 0 ? (size_t)view.len : 1);
    if (mask->open == NULL) {
        PyBuffer_Release(&view);
        Py_XDECREF(owned);
        PyErr_NoMemory();
        return -1;
    }
    const unsigned char *bytes = (const unsigned char *)view.buf;
    for (Py_ssize_t i = 0; i < view.len; i++) mask->open[i] = bytes[i] ? 1 : 0;
    PyBuffer_Release(&view);
    Py_XDECREF(owned);
    return 0;
}

/* The neighbours' outer sequence as a fast sequence (a list or tuple, not copied). */
typedef struct {
    PyObject *fast;
    PyObject **items;
    Py_ssize_t size;
} Neighbours;

static int neighbours_open(PyObject *neighbours, Neighbours *out) {
    out->fast = PySequence_Fast(neighbours, "neighbours must be a sequence");
    if (out->fast == NULL) return -1;
    out->items = PySequence_Fast_ITEMS(out->fast);
    out->size = PySequence_Fast_GET_SIZE(out->fast);
    return 0;
}

/* The tuple of ``cell``'s neighbours (borrowed), checked. */
static PyObject *around(const Neighbours *nbs, Py_ssize_t cell) {
    if (cell < 0 || cell >= nbs->size) {
        PyErr_Format(PyExc_IndexError, "cell %zd outside the neighbours (%zd cells)", cell,
                     nbs->size);
        return NULL;
    }
    PyObject *row = nbs->items[cell];
    if (!PyTuple_Check(row)) {
        PyErr_SetString(PyExc_TypeError, "neighbours must hold tuples of cells");
        return NULL;
    }
    return row;
}

static int cell_of(PyObject *item, Py_ssize_t size, Py_ssize_t *cell) {
    Py_ssize_t value = PyLong_AsSsize_t(item);
    if (value == -1 && PyErr_Occurred()) return -1;
    if (value < 0 || value >= size) {
        PyErr_Format(PyExc_IndexError, "cell %zd outside the mask (%zd cells)", value, size);
        return -1;
    }
    *cell = value;
    return 0;
}

/* A growable array of cells (and, for the searches that need them, their int objects). */
typedef struct {
    Py_ssize_t *cells;
    PyObject **objects; /* borrowed */
    Py_ssize_t length, capacity;
} Cells;

static int cells_push(Cells *list, Py_ssize_t cell, PyObject *object) {
    if (list->length == list->capacity) {
        Py_ssize_t capacity = list->capacity ? 2 * list->capacity : 64;
        Py_ssize_t *cells = (Py_ssize_t *)realloc(list->cells, capacity * sizeof(Py_ssize_t));
        if (cells == NULL) {
            PyErr_NoMemory();
            return -1;
        }
        list->cells = cells;
        PyObject **objects = (PyObject **)realloc(list->objects, capacity * sizeof(PyObject *));
        if (objects == NULL) {
            PyErr_NoMemory();
            return -1;
        }
        list->objects = objects;
        list->capacity = capacity;
    }
    list->cells[list->length] = cell;
    list->objects[list->length] = object;
    list->length++;
    return 0;
}

static void cells_free(Cells *list) {
    free(list->cells);
    free(list->objects);
    list->cells = NULL;
    list->objects = NULL;
    list->length = list->capacity = 0;
}

/* Cells of an iterable into ``list`` (objects kept alive by ``keep``, a new list). */
static int cells_from(PyObject *iterable, Py_ssize_t size, Cells *list, PyObject *keep) {
    PyObject *iterator = PyObject_GetIter(iterable);
    if (iterator == NULL) return -1;
    PyObject *item;
    while ((item = PyIter_Next(iterator)) != NULL) {
        Py_ssize_t cell;
        if (cell_of(item, size, &cell) != 0 || PyList_Append(keep, item) != 0 ||
            cells_push(list, cell, item) != 0) {
            Py_DECREF(item);
            Py_DECREF(iterator);
            return -1;
        }
        Py_DECREF(item);
    }
    Py_DECREF(iterator);
    return PyErr_Occurred() ? -1 : 0;
}

/* Marks every cell of an iterable with ``mark`` in ``marks`` (cells outside: an error). */
static int mark_cells(PyObject *iterable, unsigned char *marks, Py_ssize_t size,
                      unsigned char mark) {
    if (iterable == NULL || iterable == Py_None) return 0;
    PyObject *iterator = PyObject_GetIter(iterable);
    if (iterator == NULL) return -1;
    PyObject *item;
    while ((item = PyIter_Next(iterator)) != NULL) {
        Py_ssize_t cell;
        int failed = cell_of(item, size, &cell);
        Py_DECREF(item);
        if (failed) {
            Py_DECREF(iterator);
            return -1;
        }
        marks[cell] = mark;
    }
    Py_DECREF(iterator);
    return PyErr_Occurred() ? -1 : 0;
}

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
    if (list->length == list->capacity) {
        Py_ssize_t capacity = list->capacity ? 2 * list->capacity : 256;
        Entry *entries = (Entry *)realloc(list->entries, capacity * sizeof(Entry));
        if (entries == NULL) {
            PyErr_NoMemory();
            return -1;
        }
        list->entries = entries;
        list->capacity = capacity;
    }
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
static PyObject *distances_to(PyObject *self, PyObject *args) {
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

/* walk(neighbours, walkable, start, targets, blocked) -> list | None: walks.walk. */
static PyObject *walk(PyObject *self, PyObject *args) {
    PyObject *neighbours, *walkable, *start_object, *targets, *blocked = NULL;
    if (!PyArg_ParseTuple(args, "OOOO|O", &neighbours, &walkable, &start_object, &targets,
                          &blocked))
        return NULL;
    Mask mask = {NULL, 0};
    Neighbours nbs = {NULL, NULL, 0};
    Cells order = {0}, goal = {0};
    Py_ssize_t *parents = NULL;
    PyObject *keep = NULL, *route = NULL;
    Py_ssize_t start;
    if (mask_copy(walkable, &mask) != 0 || neighbours_open(neighbours, &nbs) != 0) goto fail;
    keep = PyList_New(0);
    if (keep == NULL) goto fail;
    if (cell_of(start_object, mask.size, &start) != 0) goto fail;
    if (cells_from(targets, mask.size, &goal, keep) != 0) goto fail;
    for (Py_ssize_t i = 0; i < goal.length; i++) {
        if (goal.cells[i] == start) {
            route = PyList_New(1);
            if (route == NULL) goto fail;
            Py_INCREF(start_object);
            PyList_SET_ITEM(route, 0, start_object);
            goto done;
        }
    }
    if (mark_cells(blocked, mask.open, mask.size, 0) != 0) goto fail;
    for (Py_ssize_t i = 0; i < goal.length; i++)
        if (mask.open[goal.cells[i]]) mask.open[goal.cells[i]] = 2;
    Py_ssize_t hit;
    if (breadth_first(&nbs, &mask, start, start_object, &order, &parents, &hit) != 0) goto fail;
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
done:
    free(mask.open);
    free(parents);
    Py_DECREF(nbs.fast);
    Py_DECREF(keep);
    cells_free(&order);
    cells_free(&goal);
    return route;
fail:
    free(mask.open);
    free(parents);
    Py_XDECREF(nbs.fast);
    Py_XDECREF(keep);
    Py_XDECREF(route);
    cells_free(&order);
    cells_free(&goal);
    return NULL;
}

/* spread(neighbours, walkable, start, blocked) -> dict: walks.spread. */
static PyObject *spread(PyObject *self, PyObject *args) {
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
    free(mask.open);
    free(parents);
    Py_DECREF(nbs.fast);
    Py_DECREF(none);
    cells_free(&order);
    return parent;
fail:
    free(mask.open);
    free(parents);
    Py_XDECREF(nbs.fast);
    Py_XDECREF(parent);
    Py_XDECREF(none);
    cells_free(&order);
    return NULL;
}

/* connects(neighbours, walkable, start, targets, blocked) -> bool: walks.connects (a search
 * from both ends, the smaller side first). */
static PyObject *connects(PyObject *self, PyObject *args) {
    PyObject *neighbours, *walkable, *start_object, *targets, *blocked = NULL;
    if (!PyArg_ParseTuple(args, "OOOO|O", &neighbours, &walkable, &start_object, &targets,
                          &blocked))
        return NULL;
    Mask mask = {NULL, 0};
    Neighbours nbs = {NULL, NULL, 0};
    Cells goal = {0}, sides[3] = {{0}, {0}, {0}}, following = {0};
    PyObject *keep = NULL, *result = NULL;
    unsigned char *side = NULL;
    Py_ssize_t start;
    if (mask_copy(walkable, &mask) != 0 || neighbours_open(neighbours, &nbs) != 0) goto fail;
    keep = PyList_New(0);
    if (keep == NULL) goto fail;
    if (cell_of(start_object, mask.size, &start) != 0) goto fail;
    if (cells_from(targets, mask.size, &goal, keep) != 0) goto fail;
    for (Py_ssize_t i = 0; i < goal.length; i++) {
        if (goal.cells[i] == start) {
            result = Py_True;
            goto done;
        }
    }
    if (mark_cells(blocked, mask.open, mask.size, 0) != 0) goto fail;
    mask.open[start] = 0;
    side = (unsigned char *)calloc(mask.size > 0 ? (size_t)mask.size : 1, 1);
    if (side == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    side[start] = 1;
    if (cells_push(&sides[1], start, NULL) != 0) goto fail;
    for (Py_ssize_t i = 0; i < goal.length; i++) {
        Py_ssize_t cell = goal.cells[i];
        if (mask.open[cell]) {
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
            PyObject *row = around(&nbs, sides[mine].cells[i]);
            if (row == NULL) goto fail;
            Py_ssize_t count = PyTuple_GET_SIZE(row);
            for (Py_ssize_t j = 0; j < count; j++) {
                Py_ssize_t nb;
                if (cell_of(PyTuple_GET_ITEM(row, j), mask.size, &nb) != 0) goto fail;
                unsigned char seen = side[nb];
                if (seen == other) {
                    result = Py_True;
                    goto done;
                }
                if (!seen && mask.open[nb]) {
                    side[nb] = (unsigned char)mine;
                    if (cells_push(&following, nb, NULL) != 0) goto fail;
                }
            }
        }
        Cells swap = sides[mine];
        sides[mine] = following;
        following = swap;
    }
done:
    Py_INCREF(result);
    free(mask.open);
    free(side);
    Py_DECREF(nbs.fast);
    Py_DECREF(keep);
    cells_free(&goal);
    for (int i = 0; i < 3; i++) cells_free(&sides[i]);
    cells_free(&following);
    return result;
fail:
    free(mask.open);
    free(side);
    Py_XDECREF(nbs.fast);
    Py_XDECREF(keep);
    cells_free(&goal);
    for (int i = 0; i < 3; i++) cells_free(&sides[i]);
    cells_free(&following);
    return NULL;
}

/* The space-time search of paths.py (find_track's dive and A*) --------------------------- */

/* A map from states (cell << 32 | tick, never negative) to values, open addressing. */
typedef struct {
    long long *keys; /* -1: empty */
    long long *values;
    Py_ssize_t length, capacity;
} States;

static int states_init(States *map, Py_ssize_t capacity) {
    map->keys = (long long *)malloc(capacity * sizeof(long long));
    map->values = (long long *)malloc(capacity * sizeof(long long));
    if (map->keys == NULL || map->values == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    memset(map->keys, 0xff, capacity * sizeof(long long));
    map->length = 0;
    map->capacity = capacity;
    return 0;
}

static void states_free(States *map) {
    free(map->keys);
    free(map->values);
    map->keys = map->values = NULL;
}

static Py_ssize_t states_slot(const States *map, long long key) {
    unsigned long long hash = (unsigned long long)key * 0x9E3779B97F4A7C15ULL;
    Py_ssize_t mask = map->capacity - 1, slot = (Py_ssize_t)(hash >> 20) & mask;
    while (map->keys[slot] != -1 && map->keys[slot] != key) slot = (slot + 1) & mask;
    return slot;
}

static int states_has(const States *map, long long key) {
    return map->keys[states_slot(map, key)] == key;
}

static long long states_get(const States *map, long long key) {
    return map->values[states_slot(map, key)];
}

static int states_put(States *map, long long key, long long value) {
    if (2 * (map->length + 1) > map->capacity) {
        States grown;
        if (states_init(&grown, 2 * map->capacity) != 0) return -1;
        for (Py_ssize_t i = 0; i < map->capacity; i++)
            if (map->keys[i] != -1) {
                Py_ssize_t slot = states_slot(&grown, map->keys[i]);
                grown.keys[slot] = map->keys[i];
                grown.values[slot] = map->values[i];
            }
        grown.length = map->length;
        states_free(map);
        *map = grown;
    }
    Py_ssize_t slot = states_slot(map, key);
    if (map->keys[slot] != key) {
        map->keys[slot] = key;
        map->length++;
    }
    map->values[slot] = value;
    return 0;
}

#define TICK_BITS 32
#define TICKS ((1LL << TICK_BITS) - 1)

/* ``mapping[key]`` as a number in ``*value``: 1 found, 0 missing, -1 error. */
static int lookup(PyObject *mapping, long long key, long long *value) {
    PyObject *object = PyLong_FromLongLong(key);
    if (object == NULL) return -1;
    PyObject *found = PyDict_GetItemWithError(mapping, object);
    Py_DECREF(object);
    if (found == NULL) return PyErr_Occurred() ? -1 : 0;
    *value = PyLong_AsLongLong(found);
    if (*value == -1 && PyErr_Occurred()) return -1;
    return 1;
}

/* The same with the key as an int object already. */
static int lookup_object(PyObject *mapping, PyObject *key, long long *value) {
    PyObject *found = PyDict_GetItemWithError(mapping, key);
    if (found == NULL) return PyErr_Occurred() ? -1 : 0;
    *value = PyLong_AsLongLong(found);
    if (*value == -1 && PyErr_Occurred()) return -1;
    return 1;
}

/* The inputs of one search: paths.Reservations' dicts and the search's own. */
typedef struct {
    Neighbours nbs;
    PyObject *goals, *at, *final, *last_use, *heuristic;
} Space;

/* Leaves the function through its clean-up when ``call`` failed (an exception is set). */
#define CHECK(call)                \
    do {                           \
        if ((call) < 0) goto fail; \
    } while (0)

/* A list of the cells of ``states`` (each state's cell held until the next state's tick). */
static PyObject *track_cells(const long long *states, Py_ssize_t count) {
    Py_ssize_t length = count ? 1 : 0;
    for (Py_ssize_t i = 1; i < count; i++) length += (states[i] & TICKS) - (states[i - 1] & TICKS);
    PyObject *cells = PyList_New(length);
    if (cells == NULL) return NULL;
    Py_ssize_t k = 0;
    for (Py_ssize_t i = 0; i < count; i++) {
        if (i > 0) {
            long long held = states[i - 1] >> TICK_BITS;
            for (long long t = (states[i - 1] & TICKS) + 1; t < (states[i] & TICKS); t++) {
                PyObject *cell = PyLong_FromLongLong(held);
                if (cell == NULL) {
                    Py_DECREF(cells);
                    return NULL;
                }
                PyList_SET_ITEM(cells, k++, cell);
            }
        }
        PyObject *cell = PyLong_FromLongLong(states[i] >> TICK_BITS);
        if (cell == NULL) {
            Py_DECREF(cells);
            return NULL;
        }
        PyList_SET_ITEM(cells, k++, cell);
    }
    return cells;
}

/* paths._dive: the cells of the dive, Py_None where it gives way to the search. */
static PyObject *dive(Space *space, long long start, long long start_tick, long long budget) {
    long long best, value, cost, since, owner, other;
    PyObject *result = NULL;
    Cells cells = {0};
    int found;
    CHECK(found = lookup(space->heuristic, start, &best));
    long long cell = start, tick = start_tick;
    CHECK(cells_push(&cells, (Py_ssize_t)cell, NULL));
    while (budget < 0 || cells.length + 4 <= budget) {
        long long spent = cells.length - 1;
        CHECK(found = lookup(space->goals, cell, &cost));
        if (found && spent + cost == best) {
            long long last = -1;
            CHECK(lookup(space->last_use, cell, &last));
            if (last <= tick) {
                result = PyList_New(cells.length);
                if (result == NULL) goto fail;
                for (Py_ssize_t i = 0; i < cells.length; i++) {
                    PyObject *object = PyLong_FromSsize_t(cells.cells[i]);
                    if (object == NULL) goto fail;
                    PyList_SET_ITEM(result, i, object);
                }
                cells_free(&cells);
                return result;
            }
        }
        CHECK(lookup(space->heuristic, cell, &value));
        long long closer = value - 1;
        tick += 1;
        PyObject *row = around(&space->nbs, (Py_ssize_t)cell);
        if (row == NULL) goto fail;
        Py_ssize_t count = PyTuple_GET_SIZE(row);
        long long next = -1;
        for (Py_ssize_t j = 0; j < count; j++) {
            PyObject *item = PyTuple_GET_ITEM(row, j);
            long long nb = PyLong_AsLongLong(item);
            if (nb == -1 && PyErr_Occurred()) goto fail;
            CHECK(found = lookup_object(space->heuristic, item, &value));
            if (!found || value != closer) continue;
            long long there = nb << TICK_BITS | tick;
            CHECK(found = lookup(space->at, there, &owner));
            if (found) continue;
            CHECK(found = lookup_object(space->final, item, &since));
            if (found && tick >= since) continue;
            CHECK(found = lookup(space->at, there - 1, &owner));
            if (found) {
                int also;
                CHECK(also = lookup(space->at, cell << TICK_BITS | tick, &other));
                if (also && other == owner) continue; /* a swap */
            }
            next = nb;
            break;
        }
        if (next < 0) break; /* no free step closer: the search goes round or waits */
        cell = next;
        CHECK(cells_push(&cells, (Py_ssize_t)cell, NULL));
    }
    cells_free(&cells);
    Py_RETURN_NONE;
fail:
    Py_XDECREF(result);
    cells_free(&cells);
    return NULL;
}

/* A queue entry of the A*: ordered by (f, h, sequence); the sequence indexes ``pushed``. */
typedef struct {
    long long f, h, sequence;
} Queued;

typedef struct {
    Queued *entries;
    Py_ssize_t length, capacity;
} Queue;

static int queued_less(const Queued *a, const Queued *b) {
    if (a->f != b->f) return a->f < b->f;
    if (a->h != b->h) return a->h < b->h;
    return a->sequence < b->sequence;
}

static int queue_push(Queue *queue, Queued entry) {
    if (queue->length == queue->capacity) {
        Py_ssize_t capacity = queue->capacity ? 2 * queue->capacity : 256;
        Queued *entries = (Queued *)realloc(queue->entries, capacity * sizeof(Queued));
        if (entries == NULL) {
            PyErr_NoMemory();
            return -1;
        }
        queue->entries = entries;
        queue->capacity = capacity;
    }
    Py_ssize_t i = queue->length++;
    while (i > 0) {
        Py_ssize_t up = (i - 1) / 2;
        if (!queued_less(&entry, &queue->entries[up])) break;
        queue->entries[i] = queue->entries[up];
        i = up;
    }
    queue->entries[i] = entry;
    return 0;
}

static Queued queue_pop(Queue *queue) {
    Queued top = queue->entries[0];
    Queued last = queue->entries[--queue->length];
    Py_ssize_t i = 0, n = queue->length;
    while (1) {
        Py_ssize_t child = 2 * i + 1;
        if (child >= n) break;
        if (child + 1 < n && queued_less(&queue->entries[child + 1], &queue->entries[child]))
            child++;
        if (!queued_less(&queue->entries[child], &last)) break;
        queue->entries[i] = queue->entries[child];
        i = child;
    }
    if (n > 0) queue->entries[i] = last;
    return top;
}

/* search(neighbours, start, start_tick, goals, at, final, last_use, horizon, move_ticks,
 * budget, heuristic) -> (cells | None, settled): paths.find_track after its heuristic (``start``
 * has an estimate), the dive first for moves of one tick; ``budget`` -1 for none. */
static PyObject *search(PyObject *self, PyObject *args) {
    PyObject *neighbours;
    long long start, start_tick, horizon, move_ticks, budget;
    Space space;
    if (!PyArg_ParseTuple(args, "OLLO!O!O!O!LLLO!", &neighbours, &start, &start_tick,
                          &PyDict_Type, &space.goals, &PyDict_Type, &space.at, &PyDict_Type,
                          &space.final, &PyDict_Type, &space.last_use, &horizon, &move_ticks,
                          &budget, &PyDict_Type, &space.heuristic))
        return NULL;
    if (move_ticks < 1) {
        PyErr_SetString(PyExc_ValueError, "move_ticks must be at least 1");
        return NULL;
    }
    long long estimate;
    int estimated = lookup(space.heuristic, start, &estimate);
    if (estimated < 0) return NULL;
    if (!estimated) {
        PyErr_Format(PyExc_KeyError, "start cell %lld has no estimate", start);
        return NULL;
    }
    if (neighbours_open(neighbours, &space.nbs) != 0) return NULL;
    States parent = {0}, closed = {0};
    Queue queue = {NULL, 0, 0};
    long long *pushed = NULL, *chain = NULL;
    Py_ssize_t pushed_length = 0, pushed_capacity = 0;
    PyObject *result = NULL;
    long long value, cost, since, owner, other, last;
    int found;
    if (move_ticks == 1) {
        PyObject *dived = dive(&space, start, start_tick, budget);
        if (dived == NULL) goto fail;
        if (dived != Py_None) {
            result = Py_BuildValue("(NO)", dived, Py_True);
            goto done;
        }
        Py_DECREF(dived);
    }
    if (states_init(&parent, 1024) != 0 || states_init(&closed, 1024) != 0) goto fail;
    long long merged = horizon + 1;
    long long first = start << TICK_BITS | start_tick;
    long long h = estimate;
    long long sequence = 0, expanded = 0;
#define RECORD(state)                                                                    \
    do {                                                                                 \
        if (pushed_length == pushed_capacity) {                                          \
            pushed_capacity = pushed_capacity ? 2 * pushed_capacity : 1024;              \
            long long *grown = (long long *)realloc(pushed, pushed_capacity * sizeof(long long)); \
            if (grown == NULL) {                                                         \
                PyErr_NoMemory();                                                        \
                goto fail;                                                               \
            }                                                                            \
            pushed = grown;                                                              \
        }                                                                                \
        pushed[pushed_length++] = (state);                                               \
    } while (0)
    {
        Queued entry = {h, h, 0};
        CHECK(queue_push(&queue, entry));
    }
    RECORD(first);
    CHECK(states_put(&parent, first, -1));
    while (queue.length) {
        Queued entry = queue_pop(&queue);
        long long state = pushed[entry.sequence];
        if (state < 0) {
            /* A goal reached: the states that lead to it, from the start. */
            state = ~state;
            Py_ssize_t count = 1;
            for (long long s = state; (s = states_get(&parent, s)) != -1;) count++;
            chain = (long long *)malloc(count * sizeof(long long));
            if (chain == NULL) {
                PyErr_NoMemory();
                goto fail;
            }
            Py_ssize_t k = count - 1;
            for (long long s = state; s != -1; s = states_get(&parent, s)) chain[k--] = s;
            PyObject *cells = track_cells(chain, count);
            if (cells == NULL) goto fail;
            result = Py_BuildValue("(NO)", cells, Py_True);
            goto done;
        }
        long long cell = state >> TICK_BITS, tick = state & TICKS;
        if (tick > merged) {
            long long key = cell << TICK_BITS | merged;
            if (states_has(&closed, key)) continue;
            CHECK(states_put(&closed, key, 0));
        } else if (states_has(&closed, state)) {
            continue;
        } else {
            CHECK(states_put(&closed, state, 0));
        }
        expanded += 1;
        if (budget >= 0 && expanded > budget) {
            result = Py_BuildValue("(OO)", Py_None, Py_False);
            goto done;
        }
        CHECK(found = lookup(space.goals, cell, &cost));
        if (found) {
            last = -1;
            CHECK(lookup(space.last_use, cell, &last));
            if (last <= tick) {
                sequence += 1;
                Queued goal = {tick - start_tick + cost, 0, sequence};
                CHECK(queue_push(&queue, goal));
                RECORD(~state);
            }
        }
        int has_since;
        CHECK(has_since = lookup(space.final, cell, &since));
        if (tick <= horizon) {
            int taken;
            CHECK(taken = lookup(space.at, state + 1, &owner));
            if (!taken && !(has_since && tick >= since - 1)) {
                long long waited = state + 1; /* never past ``merged`` */
                if (!states_has(&parent, waited) && !states_has(&closed, waited)) {
                    CHECK(states_put(&parent, waited, state));
                    sequence += 1;
                    Queued wait = {tick + 1 - start_tick + entry.h, entry.h, sequence};
                    CHECK(queue_push(&queue, wait));
                    RECORD(waited);
                }
            }
        }
        long long arrive = tick + move_ticks;
        if (move_ticks > 1) {
            int stays = 0;
            for (long long k = 1; k < move_ticks && !stays; k++) {
                CHECK(found = lookup(space.at, state + k, &owner));
                stays = found || (has_since && tick + k >= since);
            }
            if (stays) continue; /* it must stay on its cell for the move's first ticks */
        }
        long long here = cell << TICK_BITS | arrive;
        long long spent = arrive - start_tick;
        PyObject *row = around(&space.nbs, (Py_ssize_t)cell);
        if (row == NULL) goto fail;
        Py_ssize_t count = PyTuple_GET_SIZE(row);
        for (Py_ssize_t j = 0; j < count; j++) {
            PyObject *item = PyTuple_GET_ITEM(row, j);
            long long nb = PyLong_AsLongLong(item);
            if (nb == -1 && PyErr_Occurred()) goto fail;
            CHECK(found = lookup_object(space.heuristic, item, &value));
            if (!found) continue;
            long long there = nb << TICK_BITS | arrive;
            CHECK(found = lookup(space.at, there, &owner));
            if (found) continue;
            CHECK(found = lookup_object(space.final, item, &since));
            if (found && arrive >= since) continue;
            /* A swap: the robot on ``nb`` the tick before is on our cell at the arrival. */
            CHECK(found = lookup(space.at, there - 1, &owner));
            if (found) {
                int also;
                CHECK(also = lookup(space.at, here, &other));
                if (also && other == owner) continue;
            }
            if (states_has(&parent, there) ||
                states_has(&closed, arrive <= merged ? there : nb << TICK_BITS | merged))
                continue;
            CHECK(states_put(&parent, there, state));
            sequence += 1;
            Queued next = {spent + value, value, sequence};
            CHECK(queue_push(&queue, next));
            RECORD(there);
        }
    }
    result = Py_BuildValue("(OO)", Py_None, Py_True);
done:
    Py_DECREF(space.nbs.fast);
    states_free(&parent);
    states_free(&closed);
    free(queue.entries);
    free(pushed);
    free(chain);
    return result;
fail:
    Py_DECREF(space.nbs.fast);
    states_free(&parent);
    states_free(&closed);
    free(queue.entries);
    free(pushed);
    free(chain);
    Py_XDECREF(result);
    return NULL;
#undef RECORD
}

static PyMethodDef methods[] = {
    {"distances_to", distances_to, METH_VARARGS,
     "distances_to(neighbours, walkable, goals, step, wanted=()) -> dict: walks.distances_to"},
    {"walk", walk, METH_VARARGS,
     "walk(neighbours, walkable, start, targets, blocked) -> list | None: walks.walk"},
    {"spread", spread, METH_VARARGS,
     "spread(neighbours, walkable, start, blocked) -> dict: walks.spread"},
    {"connects", connects, METH_VARARGS,
     "connects(neighbours, walkable, start, targets, blocked) -> bool: walks.connects"},
    {"search", search, METH_VARARGS,
     "search(neighbours, start, start_tick, goals, at, final, last_use, horizon, move_ticks, "
     "budget, heuristic) -> (cells | None, settled): paths.find_track's search"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_searches",
    "The searches of tilebots.executor.walks and paths, compiled (the same results).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__searches(void) { return PyModule_Create(&module); }
