# sphpetsc: install, test, demo.
#   make install                      Debian packages (if missing), .venv, editable install
#   make test [PYTEST_ARGS=...]       the suite on 1 process (its tests shared among
#                                     PYTEST_WORKERS serial workers), then on 2 MPI ranks
#   make test-quick                   the tests not marked slow, on 1 process and on 2 MPI ranks (< 90 s)
#   make demo                         coarse Al-Al Howell-Ball impact on 2 ranks -> runs/demo
#   make clean / make distclean       remove outputs / also the venv

SHELL := /bin/bash
.DEFAULT_GOAL := test

VENV        ?= .venv
PYTHON      := $(VENV)/bin/python
MPIRUN      ?= mpirun
PYTEST_ARGS ?=
# the serial suite's tests run in this many single-process workers at once
# (pytest-xdist; each test is still one process, COMM_WORLD of size 1)
PYTEST_WORKERS ?= $(shell nproc 2>/dev/null || echo 1)
SERIAL_PYTEST := $(PYTHON) -m pytest -n $(PYTEST_WORKERS) --dist load
DEMO_CASE   ?= cases/howell_ball_al_al_coarse.toml
DEMO_OUT    ?= runs/demo

# Debian's petsc4py needs PETSC_DIR unless the -dev package provides /usr/lib/petsc.
ifeq ($(wildcard /usr/lib/petsc),)
PETSC_DIR ?= $(lastword $(sort $(wildcard /usr/lib/petscdir/petsc*/x86_64-linux-gnu-real)))
ifneq ($(PETSC_DIR),)
export PETSC_DIR
endif
endif

# OpenMPI as root, more ranks than cores, no CMA single-copy in containers;
# a waiting rank yields its core (on a shared machine a spinning rank holds
# the core the rank it waits for needs: a 2-rank run 15-25 % faster
# under load).
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
export OMPI_MCA_rmaps_base_oversubscribe := 1
export OMPI_MCA_btl_vader_single_copy_mechanism := none
export OMPI_MCA_mpi_yield_when_idle := 1
export OMP_NUM_THREADS := 1

# $(call run_pytest,LABEL,COMMAND): run COMMAND; fail on any non-zero status,
# including pytest's 5 (no tests collected) and timeout's 124 (hang).
define run_pytest
	@echo "make test: pytest on $(1)"
	@[ -t 1 ] || export PY_COLORS=0; $(2); rc=$$?; \
	if [ $$rc -eq 5 ]; then \
	    echo "make test: FAILED on $(1): pytest collected no tests (exit 5)" >&2; exit 5; \
	elif [ $$rc -eq 124 ]; then \
	    echo "make test: FAILED on $(1): timed out (exit 124), a rank hung" >&2; exit 124; \
	elif [ $$rc -ne 0 ]; then \
	    echo "make test: FAILED on $(1) (exit $$rc)" >&2; exit $$rc; \
	fi; \
	echo "make test: passed on $(1)"
endef

.PHONY: install test test-quick demo clean distclean

install:
	@bash scripts/bootstrap.sh

test: install
	$(call run_pytest,1 process,$(SERIAL_PYTEST) $(PYTEST_ARGS))
	$(call run_pytest,2 MPI ranks,timeout 900 $(MPIRUN) -n 2 --oversubscribe $(PYTHON) -m pytest $(PYTEST_ARGS))

test-quick: install
	$(call run_pytest,1 process (quick),$(SERIAL_PYTEST) -q -m "not slow" $(PYTEST_ARGS))
	$(call run_pytest,2 MPI ranks (quick),timeout 300 $(MPIRUN) -n 2 --oversubscribe $(PYTHON) -m pytest -q -m "not slow" $(PYTEST_ARGS))

demo: install
	$(MPIRUN) -n 2 $(PYTHON) -m sphpetsc run $(DEMO_CASE) --out $(DEMO_OUT)
	$(PYTHON) -m sphpetsc measure $(DEMO_OUT) --compare
	$(PYTHON) -m sphpetsc plot $(DEMO_OUT)

clean:
	rm -rf runs build dist .pytest_cache .hypothesis *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +
	@# the editable install's metadata (*.egg-info) is gone: make bootstrap redo it
	rm -f $(VENV)/.sphpetsc-installed

distclean: clean
	rm -rf $(VENV)
