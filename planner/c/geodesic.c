/* The module tilebots.planner._geodesic: the planner's breadth-first searches on large grids,
 * compiled, with the same results as their Python versions in planner/workspace.py and
 * planner/configuration.py (tests/planner/test_compiled.py holds the two to each other).
 *
 * A grid is given by its height, its width and ``free``, one byte per flat cell (nonzero:
 * free); cells are flat indices ``row * width + col``. Distances a search never reaches are
 * UNREACHABLE, as in workspace.py. The searches go level by level over a queue and mark the
 * cells they reach with a stamp (one counter per search), so that no table the size of the
 * grid is cleared between searches.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define UNREACHABLE (1 << 24)

/* The scratch tables of the searches, grown to the largest grid asked: the stamp of the
 * search that last reached each cell, and the queue of cells. */
static uint32_t *stamps = NULL;
static int32_t *queue = NULL;
static Py_ssize_t scratch_size = 0;
static uint32_t stamp = 0;

static int scratch(Py_ssize_t size) {
    if (size > scratch_size) {
        uint32_t *more_stamps = (uint32_t *)calloc((size_t)size, sizeof *more_stamps);
        int32_t *more_queue = (int32_t *)malloc((size_t)size * sizeof *more_queue);
        if (more_stamps == NULL || more_queue == NULL) {
            free(more_stamps);
            free(more_queue);
            PyErr_NoMemory();
            return -1;
        }
        free(stamps);
        free(queue);
        stamps = more_stamps;
        queue = more_queue;
        scratch_size = size;
        stamp = 0;
    }
    return 0;
}

/* A fresh stamp; on wrapping round, every cell is unmarked again. */
static uint32_t next_stamp(void) {
    if (++stamp == 0) {
        memset(stamps, 0, (size_t)scratch_size * sizeof *stamps);
        stamp = 1;
    }
    return stamp;
}

typedef struct {
    Py_buffer free;
    Py_ssize_t height, width, size;
} Grid;

static int grid_open(PyObject *free, Py_ssize_t height, Py_ssize_t width, Grid *grid) {
    if (height < 0 || width < 0) {
        PyErr_SetString(PyExc_ValueError, "height and width must not be negative");
        return -1;
    }
    if (PyObject_GetBuffer(free, &grid->free, PyBUF_SIMPLE) != 0) return -1;
    grid->height = height;
    grid->width = width;
    grid->size = height * width;
    if (grid->free.len != grid->size) {
        PyBuffer_Release(&grid->free);
        PyErr_SetString(PyExc_ValueError, "free must hold one byte per cell");
        return -1;
    }
    if (scratch(grid->size) != 0) {
        PyBuffer_Release(&grid->free);
        return -1;
    }
    return 0;
}

/* The free edge neighbours of ``cell`` into ``out`` (at most 4); their count. */
static inline int free_neighbours(const Grid *grid, const unsigned char *open, Py_ssize_t cell,
                                  Py_ssize_t *out) {
    Py_ssize_t width = grid->width, row = cell / width, col = cell % width;
    int count = 0;
    /* NEIGHBOUR_STEPS' order does not matter here: levels, not paths, are returned. */
    if (row > 0 && open[cell - width]) out[count++] = cell - width;
    if (row < grid->height - 1 && open[cell + width]) out[count++] = cell + width;
    if (col > 0 && open[cell - 1]) out[count++] = cell - 1;
    if (col < width - 1 && open[cell + 1]) out[count++] = cell + 1;
    return count;
}

static int index_buffer(PyObject *object, Py_buffer *view, Py_ssize_t size, const char *what) {
    if (PyObject_GetBuffer(object, view, PyBUF_FORMAT | PyBUF_C_CONTIGUOUS) != 0) return -1;
    if (view->itemsize != 8 || view->format == NULL ||
        (strcmp(view->format, "q") != 0 && strcmp(view->format, "l") != 0)) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_TypeError, "%s must be 64-bit integers", what);
        return -1;
    }
    const int64_t *cells = (const int64_t *)view->buf;
    for (Py_ssize_t i = 0; i < view->len / 8; i++) {
        if (cells[i] < 0 || cells[i] >= size) {
            PyBuffer_Release(view);
            PyErr_Format(PyExc_ValueError, "%s: cell %lld is outside the grid", what,
                         (long long)cells[i]);
            return -1;
        }
    }
    return 0;
}

static int out_buffer(PyObject *object, Py_buffer *view, Py_ssize_t count) {
    if (PyObject_GetBuffer(object, view, PyBUF_WRITABLE | PyBUF_FORMAT | PyBUF_C_CONTIGUOUS) != 0)
        return -1;
    if (view->itemsize != 4 || view->format == NULL ||
        (strcmp(view->format, "i") != 0 && strcmp(view->format, "l") != 0) ||
        view->len != count * 4) {
        PyBuffer_Release(view);
        PyErr_SetString(PyExc_ValueError, "out must be a C-contiguous int32 array of the right size");
        return -1;
    }
    return 0;
}

/* The arguments of among and rows: the grid, the cells and the output table, of ``count * size``
 * entries per cell of the grid when ``per_grid_cell``, else of ``count * count``. */
static int open_table(PyObject *args, Grid *grid, Py_buffer *cells, Py_buffer *out,
                      int per_grid_cell) {
    PyObject *free_object, *cells_object, *out_object;
    Py_ssize_t height, width;
    if (!PyArg_ParseTuple(args, "OnnOO", &free_object, &height, &width, &cells_object,
                          &out_object))
        return -1;
    if (grid_open(free_object, height, width, grid) != 0) return -1;
    if (index_buffer(cells_object, cells, grid->size, "cells") != 0) {
        PyBuffer_Release(&grid->free);
        return -1;
    }
    Py_ssize_t count = cells->len / 8;
    if (out_buffer(out_object, out, count * (per_grid_cell ? grid->size : count)) != 0) {
        PyBuffer_Release(cells);
        PyBuffer_Release(&grid->free);
        return -1;
    }
    return 0;
}

/* among(free, height, width, points, out): out[i, j] = the geodesic distance between points i
 * and j (int64 cells, each once), as Workspace.geodesic_among. The search from point i looks
 * for the points after it only and stops once it has reached them; the points before it come
 * from their own searches (distances are symmetric). */
static PyObject *geodesic_among(PyObject *self, PyObject *args) {
    Grid grid;
    Py_buffer points_view, out_view;
    if (open_table(args, &grid, &points_view, &out_view, 0) != 0) return NULL;
    Py_ssize_t count = points_view.len / 8;
    const unsigned char *open = (const unsigned char *)grid.free.buf;
    const int64_t *points = (const int64_t *)points_view.buf;
    int32_t *out = (int32_t *)out_view.buf;
    int32_t *position = (int32_t *)malloc((size_t)(grid.size > 0 ? grid.size : 1) * sizeof *position);
    if (position == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    for (Py_ssize_t c = 0; c < grid.size; c++) position[c] = -1;
    for (Py_ssize_t i = 0; i < count; i++) position[points[i]] = (int32_t)i;
    for (Py_ssize_t i = 0; i < count * count; i++) out[i] = UNREACHABLE;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < count; i++) {
        int32_t *row = out + i * count;
        row[i] = 0;
        for (Py_ssize_t j = 0; j < i; j++) row[j] = out[j * count + i];
        Py_ssize_t missing = count - 1 - i;
        Py_ssize_t source = (Py_ssize_t)points[i];
        if (missing == 0 || !open[source]) continue;
        uint32_t mark = next_stamp();
        stamps[source] = mark;
        queue[0] = (int32_t)source;
        Py_ssize_t head = 0, tail = 1;
        int32_t level = 0;
        while (head < tail && missing > 0) {
            level++;
            Py_ssize_t end = tail;
            for (; head < end; head++) {
                Py_ssize_t around[4];
                int found = free_neighbours(&grid, open, queue[head], around);
                for (int k = 0; k < found; k++) {
                    Py_ssize_t next = around[k];
                    if (stamps[next] == mark) continue;
                    stamps[next] = mark;
                    queue[tail++] = (int32_t)next;
                    int32_t at = position[next];
                    if (at > i) {
                        row[at] = level;
                        missing--;
                    }
                }
            }
        }
    }
    Py_END_ALLOW_THREADS
    free(position);
done:
    PyBuffer_Release(&out_view);
    PyBuffer_Release(&points_view);
    PyBuffer_Release(&grid.free);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

/* rows(free, height, width, sources, out): out[i, c] = the geodesic distance from source i to
 * cell c, for every cell (a source on an obstacle reaches only itself), as
 * Workspace.geodesic_row. */
static PyObject *geodesic_rows(PyObject *self, PyObject *args) {
    Grid grid;
    Py_buffer sources_view, out_view;
    if (open_table(args, &grid, &sources_view, &out_view, 1) != 0) return NULL;
    Py_ssize_t count = sources_view.len / 8;
    const unsigned char *open = (const unsigned char *)grid.free.buf;
    const int64_t *sources = (const int64_t *)sources_view.buf;
    int32_t *out = (int32_t *)out_view.buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < count; i++) {
        int32_t *row = out + i * grid.size;
        for (Py_ssize_t c = 0; c < grid.size; c++) row[c] = UNREACHABLE;
        Py_ssize_t source = (Py_ssize_t)sources[i];
        row[source] = 0;
        if (!open[source]) continue;
        queue[0] = (int32_t)source;
        Py_ssize_t head = 0, tail = 1;
        while (head < tail) {
            Py_ssize_t cell = queue[head++];
            int32_t step = row[cell] + 1;
            Py_ssize_t around[4];
            int found = free_neighbours(&grid, open, cell, around);
            for (int k = 0; k < found; k++) {
                if (row[around[k]] != UNREACHABLE) continue;
                row[around[k]] = step;
                queue[tail++] = (int32_t)around[k];
            }
        }
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&out_view);
    PyBuffer_Release(&sources_view);
    PyBuffer_Release(&grid.free);
    Py_RETURN_NONE;
}

/* tile_levels(free, height, width, tiles, source, robot, dropoff) -> (to_robot, beside): a BFS
 * from ``source`` over the tiles (a little-endian bit mask over the flat cells, as bytes),
 * as configuration._levels_reached: the first level that reaches ``robot`` and the first that
 * reaches a free neighbour of ``dropoff`` (0: ``source`` is one; -1: never, or the cell is
 * -1). A search from an obstacle reaches nothing; it steps onto tile cells only. */
static PyObject *tile_levels(PyObject *self, PyObject *args) {
    PyObject *free_object;
    Py_buffer tiles;
    Py_ssize_t height, width, source, robot, dropoff;
    if (!PyArg_ParseTuple(args, "Onny*nnn", &free_object, &height, &width, &tiles, &source,
                          &robot, &dropoff))
        return NULL;
    Grid grid;
    if (grid_open(free_object, height, width, &grid) != 0) {
        PyBuffer_Release(&tiles);
        return NULL;
    }
    long to_robot = -1, beside = -1;
    if (source < 0 || source >= grid.size || robot < -1 || robot >= grid.size || dropoff < -1 ||
        dropoff >= grid.size) {
        PyErr_SetString(PyExc_ValueError, "a cell is outside the grid");
        goto done;
    }
    const unsigned char *open = (const unsigned char *)grid.free.buf;
    const unsigned char *bits = (const unsigned char *)tiles.buf;
    Py_ssize_t bit_count = tiles.len * 8;
    uint32_t mark = next_stamp();
    Py_ssize_t around[4];
    int around_count = 0;
    if (dropoff >= 0 && open[dropoff]) around_count = free_neighbours(&grid, open, dropoff, around);
    int pending = (robot >= 0) + (around_count > 0);
    if (robot == source) {
        to_robot = 0;
        pending--;
    }
    for (int k = 0; k < around_count; k++) {
        if (around[k] == source) {
            beside = 0;
            pending--;
            break;
        }
    }
    if (pending > 0 && open[source]) {
        stamps[source] = mark;
        queue[0] = (int32_t)source;
        Py_ssize_t head = 0, tail = 1;
        long level = 0;
        while (head < tail && pending > 0) {
            level++;
            Py_ssize_t end = tail;
            for (; head < end; head++) {
                Py_ssize_t cell = queue[head], row = cell / width, col = cell % width;
                Py_ssize_t step[4];
                int count = 0;
                if (row > 0) step[count++] = cell - width;
                if (row < height - 1) step[count++] = cell + width;
                if (col > 0) step[count++] = cell - 1;
                if (col < width - 1) step[count++] = cell + 1;
                for (int k = 0; k < count; k++) {
                    Py_ssize_t next = step[k];
                    if (stamps[next] == mark || next >= bit_count ||
                        !(bits[next >> 3] >> (next & 7) & 1))
                        continue;
                    stamps[next] = mark;
                    queue[tail++] = (int32_t)next;
                    if (next == robot && to_robot == -1) {
                        to_robot = level;
                        pending--;
                    }
                    if (beside == -1) {
                        for (int g = 0; g < around_count; g++) {
                            if (around[g] == next) {
                                beside = level;
                                pending--;
                                break;
                            }
                        }
                    }
                }
            }
        }
    }
done:
    PyBuffer_Release(&tiles);
    PyBuffer_Release(&grid.free);
    if (PyErr_Occurred()) return NULL;
    return Py_BuildValue("(ll)", to_robot, beside);
}

static PyMethodDef methods[] = {
    {"among", geodesic_among, METH_VARARGS,
     "among(free, height, width, points, out): Workspace.geodesic_among into out (int32)"},
    {"rows", geodesic_rows, METH_VARARGS,
     "rows(free, height, width, sources, out): Workspace.geodesic_row of each source into out"},
    {"tile_levels", tile_levels, METH_VARARGS,
     "tile_levels(free, height, width, tiles, source, robot, dropoff) -> (to_robot, beside): "
     "configuration._levels_reached for a robot cell and a dropoff's free neighbours"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_geodesic",
    "The planner's breadth-first searches on large grids, compiled (the same results).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__geodesic(void) { return PyModule_Create(&module); }
