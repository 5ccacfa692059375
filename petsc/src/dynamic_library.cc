// The plugin as a PETSc dynamic library: `-dll_append <dir>/libwarmstart_petsc_dynamic.so` makes
// PetscInitialize open it and call PetscDLLibraryRegister_warmstart_petsc_dynamic (PETSc derives
// the name from the file's: lib<name>.so), which registers the KSPGuess type "warmstart", so that
// a PETSc program that knows nothing of this library can select it with -ksp_guess_type warmstart.
#include <petscksp.h>

#include "warmstart_petsc/warm_start_guess.h"

extern "C" PetscErrorCode PetscDLLibraryRegister_warmstart_petsc_dynamic(void) {
  return warmstart::petsc::RegisterWarmStartGuess();
}
