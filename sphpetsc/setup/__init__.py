"""Case set-up: the case file and its settings, shapes, lattices."""
