/* The package's _crossing (setup.py) is this library as a plain shared object for ctypes
 * (simulation/c_controller.py); this empty module only lets Python import it too (pkgutil walks
 * the package's modules). Not part of libcrossing (the Makefile does not build it). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

static struct PyModuleDef crossing_module = {
    PyModuleDef_HEAD_INIT,
    "_crossing",
    "The crossing controller's C library (controller.h), loaded by ctypes: no Python functions.",
    0,
    NULL,
};

PyMODINIT_FUNC PyInit__crossing(void) { return PyModule_Create(&crossing_module); }
