"""Running a case: the run loop, checkpoints and restart."""
