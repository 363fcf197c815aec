/* paths.py's space-time search, compiled: find_track's dive and A* (``search``). */
#include "searches.h"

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

/* The inputs of one search: paths.Reservations' dicts and the search's own. */
typedef struct {
    Neighbours nbs;
    PyObject *goals, *at, *final, *last_use, *heuristic;
} Space;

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
    long long best = 0, value = 0, cost = 0, since = 0, owner = 0, other = 0;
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
    Queued *entries = room(queue->entries, queue->length, queue->capacity, sizeof *entries,
                           &queue->capacity);
    if (entries == NULL) return -1;
    queue->entries = entries;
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
PyObject *searches_search(PyObject *self, PyObject *args) {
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
    long long value = 0, cost = 0, since = 0, owner = 0, other = 0, last = 0;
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
        long long *grown = room(pushed, pushed_length, pushed_capacity, sizeof *pushed,  \
                                &pushed_capacity);                                       \
        if (grown == NULL) goto fail;                                                    \
        pushed = grown;                                                                  \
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
    goto done;
fail:
    Py_CLEAR(result);
done:
    Py_XDECREF(space.nbs.fast);
    states_free(&parent);
    states_free(&closed);
    free(queue.entries);
    free(pushed);
    free(chain);
    return result;
#undef RECORD
}


/* ``object.name`` as a number in ``*value`` (0, or -1 with an exception set). */
static int number_of(PyObject *object, const char *name, long long *value) {
    PyObject *attribute = PyObject_GetAttrString(object, name);
    if (attribute == NULL) return -1;
    *value = PyLong_AsLongLong(attribute);
    Py_DECREF(attribute);
    return (*value == -1 && PyErr_Occurred()) ? -1 : 0;
}

/* reserve(tracks, now) -> (at, final, last_use, horizon): paths.Reservations' tables of the
 * tracks from tick ``now`` on, built in the same order as its Python version (_reserve). */
PyObject *searches_reserve(PyObject *self, PyObject *args) {
    PyObject *tracks_in;
    long long now;
    if (!PyArg_ParseTuple(args, "OL", &tracks_in, &now)) return NULL;
    PyObject *tracks = PySequence_Fast(tracks_in, "tracks must be iterable");
    if (tracks == NULL) return NULL;
    PyObject *at = PyDict_New(), *final = PyDict_New(), *last_use = PyDict_New();
    PyObject *forever = PyLong_FromLongLong(1LL << 60);
    PyObject *cells = NULL, *owner = NULL, *end_object = NULL, *result = NULL;
    long long horizon = now;
    if (at == NULL || final == NULL || last_use == NULL || forever == NULL) goto fail;
    Py_ssize_t count = PySequence_Fast_GET_SIZE(tracks);
    PyObject **items = PySequence_Fast_ITEMS(tracks);
    for (Py_ssize_t index = 0; index < count; index++) {
        PyObject *track = items[index];
        long long start, end;
        if (number_of(track, "start", &start) != 0 || number_of(track, "end", &end) != 0)
            goto fail;
        PyObject *listed = PyObject_GetAttrString(track, "cells");
        if (listed == NULL) goto fail;
        cells = PySequence_Fast(listed, "a track's cells must be a sequence");
        Py_DECREF(listed);
        if (cells == NULL) goto fail;
        Py_ssize_t length = PySequence_Fast_GET_SIZE(cells);
        if (length == 0) {
            PyErr_SetString(PyExc_ValueError, "a track has at least one cell");
            goto fail;
        }
        PyObject **cell_items = PySequence_Fast_ITEMS(cells);
        if (end > horizon) horizon = end;
        long long first = start > now ? start : now;
        owner = PyLong_FromSsize_t(index);
        if (owner == NULL) goto fail;
        for (Py_ssize_t i = (Py_ssize_t)(first - start); i < length; i++) {
            long long tick = start + i;
            PyObject *cell_object = cell_items[i];
            long long cell = PyLong_AsLongLong(cell_object);
            if (cell == -1 && PyErr_Occurred()) goto fail;
            PyObject *key = PyLong_FromLongLong(cell << TICK_BITS | tick);
            if (key == NULL) goto fail;
            int failed = PyDict_SetItem(at, key, owner);
            Py_DECREF(key);
            if (failed) goto fail;
            long long last;
            int found;
            CHECK(found = lookup_object(last_use, cell_object, &last));
            if (!found || last < tick) {
                PyObject *value = PyLong_FromLongLong(tick);
                if (value == NULL) goto fail;
                failed = PyDict_SetItem(last_use, cell_object, value);
                Py_DECREF(value);
                if (failed) goto fail;
            }
        }
        Py_CLEAR(owner);
        end_object = PyLong_FromLongLong(end);
        if (end_object == NULL) goto fail;
        PyObject *final_cell = cell_items[length - 1];
        if (PyDict_SetItem(final, final_cell, end_object) != 0 ||
            PyDict_SetItem(last_use, final_cell, forever) != 0)
            goto fail;
        Py_CLEAR(end_object);
        Py_CLEAR(cells);
    }
    result = Py_BuildValue("(OOOL)", at, final, last_use, horizon);
fail:
    Py_DECREF(tracks);
    Py_XDECREF(at);
    Py_XDECREF(final);
    Py_XDECREF(last_use);
    Py_XDECREF(forever);
    Py_XDECREF(cells);
    Py_XDECREF(owner);
    Py_XDECREF(end_object);
    return result;
}
