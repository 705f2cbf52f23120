/* The PETSc/SLEPc headers restube's bindings are generated from (see build.rs). */
#include <petscsnes.h>
#include <petscksp.h>
#include <slepceps.h>
