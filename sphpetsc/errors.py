"""Error types: bad user input (exit status 2) and a diverging run."""


class CaseError(Exception):
    """Bad input: a malformed case file, an unknown material, a bad option.

    The message is one line that names the field and what is wrong; the CLI
    prints it on every rank and exits with status 2.
    """


class SimulationError(Exception):
    """A run that cannot go on (NaN, a particle leaving the domain, a failed
    PPE solve); the message names the reason, step and time."""


class LibraryError(SimulationError):
    """A run stopped by an error inside PETSc or hypre (a preconditioner
    whose set-up fails, an operation the matrix type lacks). It may be raised
    on one rank only while the others wait inside the library, so the CLI
    prints it on the rank that raised it and aborts the communicator."""
