"""The linear solvers: the pressure Poisson equation on PETSc (KSP)."""
