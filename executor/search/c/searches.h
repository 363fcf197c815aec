/* What the compiled searches share: the masks, neighbours and lists of cells they work on,
 * and the module's functions (walks.c: walks.py's searches; tracks.c: paths.py's). */
#ifndef TILEBOTS_SEARCHES_H
#define TILEBOTS_SEARCHES_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdlib.h>
#include <string.h>

/* A copy of the mask (so the search may mark cells) with its length. */
typedef struct {
    unsigned char *open;
    Py_ssize_t size;
} Mask;

static inline int mask_copy(PyObject *walkable, Mask *mask) {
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

static inline int neighbours_open(PyObject *neighbours, Neighbours *out) {
    out->fast = PySequence_Fast(neighbours, "neighbours must be a sequence");
    if (out->fast == NULL) return -1;
    out->items = PySequence_Fast_ITEMS(out->fast);
    out->size = PySequence_Fast_GET_SIZE(out->fast);
    return 0;
}

/* The tuple of ``cell``'s neighbours (borrowed), checked. */
static inline PyObject *around(const Neighbours *nbs, Py_ssize_t cell) {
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

static inline int cell_of(PyObject *item, Py_ssize_t size, Py_ssize_t *cell) {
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

/* Room for one more item in an array of ``capacity`` items of ``size`` bytes holding
 * ``length``: the same array, or one twice as large (64 items at first); NULL with
 * MemoryError set where there is no memory (and ``*grown`` untouched). The new capacity
 * goes to ``*grown``, so that arrays sharing one capacity can grow together. */
static inline void *room(void *items, Py_ssize_t length, Py_ssize_t capacity, size_t size,
                         Py_ssize_t *grown) {
    if (length < capacity) {
        *grown = capacity;
        return items;
    }
    Py_ssize_t larger_capacity = capacity ? 2 * capacity : 64;
    void *larger = realloc(items, (size_t)larger_capacity * size);
    if (larger == NULL) {
        PyErr_NoMemory();
        return NULL;
    }
    *grown = larger_capacity;
    return larger;
}

static inline int cells_push(Cells *list, Py_ssize_t cell, PyObject *object) {
    Py_ssize_t capacity;
    Py_ssize_t *cells = room(list->cells, list->length, list->capacity, sizeof *cells, &capacity);
    if (cells == NULL) return -1;
    list->cells = cells;
    PyObject **objects = room(list->objects, list->length, list->capacity, sizeof *objects,
                              &capacity);
    if (objects == NULL) return -1;
    list->objects = objects;
    list->capacity = capacity;
    list->cells[list->length] = cell;
    list->objects[list->length] = object;
    list->length++;
    return 0;
}

static inline void cells_free(Cells *list) {
    free(list->cells);
    free(list->objects);
    list->cells = NULL;
    list->objects = NULL;
    list->length = list->capacity = 0;
}

/* Cells of an iterable into ``list`` (objects kept alive by ``keep``, a new list). */
static inline int cells_from(PyObject *iterable, Py_ssize_t size, Cells *list, PyObject *keep) {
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
static inline int mark_cells(PyObject *iterable, unsigned char *marks, Py_ssize_t size,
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

/* ``mapping[key]`` as a number in ``*value``: 1 found, 0 missing, -1 error. */
static inline int lookup(PyObject *mapping, long long key, long long *value) {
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
static inline int lookup_object(PyObject *mapping, PyObject *key, long long *value) {
    PyObject *found = PyDict_GetItemWithError(mapping, key);
    if (found == NULL) return PyErr_Occurred() ? -1 : 0;
    *value = PyLong_AsLongLong(found);
    if (*value == -1 && PyErr_Occurred()) return -1;
    return 1;
}

/* Leaves the function through its clean-up when ``call`` failed (an exception is set). */
#define CHECK(call)                \
    do {                           \
        if ((call) < 0) goto fail; \
    } while (0)

PyObject *searches_distances_to(PyObject *self, PyObject *args);
PyObject *searches_walk(PyObject *self, PyObject *args);
PyObject *searches_spread(PyObject *self, PyObject *args);
PyObject *searches_connects(PyObject *self, PyObject *args);
PyObject *searches_search(PyObject *self, PyObject *args);
PyObject *searches_reserve(PyObject *self, PyObject *args);
PyObject *searches_changed_distances(PyObject *self, PyObject *args);

#endif
