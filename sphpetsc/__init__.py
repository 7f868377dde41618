"""sphpetsc: parallel SPH-projection solver for high-velocity impact, on PETSc."""

__version__ = "0.2.0"
